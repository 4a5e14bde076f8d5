"""The drill messages' wire format (CDR, as ROS 2 writes it) packed and unpacked without Python
messages.

rclpy turns every message it takes or publishes into a Python object field by field: on the
lockstep path a state built and serialized and a command deserialized cost the plant more than
its step (docs/benchmarks.md, "Where the time goes"). A :class:`Codec` packs a message's fields
from plain values to the bytes rclpy would write, and unpacks bytes into a named tuple of the
fields, with the layout derived from the message class's own field list (nested messages
flattened: ``header.stamp.sec`` is the field ``header_stamp_sec``).

The encoding is CDR version 1, little endian (the encapsulation ``00 01 00 00``): each primitive
aligned to its size (counted from after the encapsulation), a string a ``uint32`` length with its
NUL then the bytes and the NUL, a sequence a ``uint32`` count then its elements.
:meth:`Codec.matches` checks the codec against rclpy's serializer both ways on a message: a node
checks it once and takes rclpy's messages if they disagree (another rmw, another CDR version).
"""
from __future__ import annotations

import importlib
import struct
from collections import namedtuple
from typing import Any, Sequence

#: CDR, little endian, no options
ENCAPSULATION = b"\x00\x01\x00\x00"

#: at most this many whole-message layouts are kept (lengths of the strings and sequences)
MAX_LAYOUTS = 64

#: ROS primitive type -> struct code (its size is its CDR alignment)
PRIMITIVES = {"boolean": "?", "octet": "B", "uint8": "B", "int8": "b", "char": "B",
              "int16": "h", "uint16": "H", "int32": "i", "uint32": "I", "int64": "q",
              "uint64": "Q", "float": "f", "double": "d"}


def _fields(msg_class: type, prefix: str = "") -> list[tuple[str, str]]:
    """The flattened (name, ROS type) fields of a message class, nested messages expanded."""
    out: list[tuple[str, str]] = []
    for name, ros_type in msg_class.get_fields_and_field_types().items():
        if ros_type in PRIMITIVES or ros_type == "string" or ros_type.startswith("sequence<"):
            out.append((prefix + name, ros_type))
            continue
        if "/" not in ros_type or "[" in ros_type or "<" in ros_type:
            raise TypeError(f"{msg_class.__name__}.{name}: type {ros_type!r} has no codec")
        package, type_name = ros_type.split("/")
        nested = getattr(importlib.import_module(f"{package}.msg"), type_name)
        out.extend(_fields(nested, f"{prefix}{name}_"))
    return out


def _segments(fields: list[tuple[str, str]]) -> list[tuple[str, Any]]:
    """Runs of primitives (packed with one struct call), strings and sequences, in field order."""
    segments: list[tuple[str, Any]] = []
    run: list[str] = []
    for _name, ros_type in fields:
        if ros_type in PRIMITIVES:
            run.append(PRIMITIVES[ros_type])
            continue
        if run:
            segments.append(("run", tuple(run)))
            run = []
        if ros_type == "string":
            segments.append(("string", None))
        else:
            element = ros_type[len("sequence<"):-1]
            if element not in PRIMITIVES or element in ("boolean", "char"):
                raise TypeError(f"sequence of {element!r} has no codec")
            segments.append(("sequence", PRIMITIVES[element]))
    if run:
        segments.append(("run", tuple(run)))
    return segments


def _pad(offset: int, size: int) -> int:
    return -offset % size


class Codec:
    """CDR bytes of one message type from plain values, and back (module docstring).

    Parameters
    ----------
    msg_class : type
        A ROS message class (``drill_msgs.msg.DrillState``) of primitives, strings, sequences of
        numbers and nested such messages.

    fast : bool
        Pack and unpack here; False: through rclpy's messages and serializer (the same fields, as
        slowly as before; :func:`checked_codec`).

    Attributes
    ----------
    Fields : type
        The named tuple :meth:`decode` returns and :meth:`encode` takes: one field per flattened
        message field, in the message's order.
    """

    def __init__(self, msg_class: type, fast: bool = True) -> None:
        self.msg_class = msg_class
        self.fast = fast
        self._fields = _fields(msg_class)
        self.Fields = namedtuple(f"{msg_class.__name__}Fields",  # type: ignore[misc]
                                 [name for name, _ in self._fields])
        self._segments = _segments(self._fields)
        #: each flattened field's attribute path in the message (header_stamp_sec -> header,
        #: stamp, sec), resolved once
        self._paths = [_path(msg_class, name) for name, _ in self._fields]
        self._runs: dict[tuple[int, int], struct.Struct] = {}
        #: whole-message structs by the lengths of the strings and sequences (a stream has few)
        self._messages: dict[tuple[int, ...], struct.Struct] = {}
        #: the layout of the message decoded last (its struct, and each segment's kind and
        #: length): the next message of a stream most often has the same, and is then unpacked
        #: with one struct call (:meth:`_decode_as_last`)
        self._last_layout: tuple[struct.Struct, list[tuple[str, int]]] | None = None

    def _run(self, index: int, codes: tuple[str, ...], offset: int) -> struct.Struct:
        """The struct of a run of primitives starting at ``offset`` (mod 8), with its padding."""
        key = (index, offset % 8)
        found = self._runs.get(key)
        if found is None:
            fmt, at = "<", offset % 8
            for code in codes:
                size = struct.calcsize(code)
                fmt += "x" * _pad(at, size) + code
                at += _pad(at, size) + size
            found = self._runs[key] = struct.Struct(fmt)
        return found

    def encode(self, values: Sequence[Any]) -> bytes:
        """CDR bytes of a message with these field values (flattened, in field order; strings as
        ``str``, sequences as sequences of numbers)."""
        if not self.fast:
            from rclpy.serialization import serialize_message
            return serialize_message(self.to_message(values))
        flat: list[Any] = []
        lengths = []
        i = 0
        for kind, spec in self._segments:
            if kind == "run":
                flat.extend(values[i:i + len(spec)])
                i += len(spec)
                continue
            item = values[i].encode() if kind == "string" else values[i]
            lengths.append(len(item))
            flat.append(len(item) + (kind == "string"))
            if kind == "string":
                flat.append(item)
            else:
                flat.extend(item)
            i += 1
        return ENCAPSULATION + self._layout(tuple(lengths)).pack(*flat)

    def _layout(self, lengths: tuple[int, ...]) -> struct.Struct:
        """The kept struct of a whole message with these string and sequence lengths."""
        st = self._messages.get(lengths)
        if st is None:
            if len(self._messages) >= MAX_LAYOUTS:
                self._messages.clear()
            st = self._messages[lengths] = self._message_struct(lengths)
        return st

    def _message_struct(self, lengths: tuple[int, ...]) -> struct.Struct:
        """The struct of a whole message whose strings (bytes) and sequences have these lengths,
        padding included."""
        fmt, at, variable = "<", 0, iter(lengths)

        def add(code: str, count: int = 1) -> None:
            nonlocal fmt, at
            size = struct.calcsize(code)
            if count:
                fmt += "x" * _pad(at, size) + (f"{count}{code}" if count != 1 else code)
                at += _pad(at, size) + size * count

        for kind, spec in self._segments:
            if kind == "run":
                for code in spec:
                    add(code)
            elif kind == "string":
                n = next(variable)
                add("I")
                fmt += f"{n + 1}s"
                at += n + 1
            else:
                add("I")
                add(spec, next(variable))
        return struct.Struct(fmt)

    def decode(self, data: bytes) -> Any:
        """The field values of a message's CDR bytes (a :attr:`Fields` named tuple).

        Raises
        ------
        ValueError
            The bytes are not this message in little-endian CDR, or are cut short.
        """
        if not self.fast:
            from rclpy.serialization import deserialize_message
            try:
                return self.Fields._make(self.values_of(deserialize_message(data,
                                                                            self.msg_class)))
            except Exception as exc:  # noqa: BLE001 - rclpy's error for bytes it cannot read
                raise ValueError(str(exc)) from None
        if data[:4] != ENCAPSULATION:
            raise ValueError(f"not little-endian CDR: encapsulation {bytes(data[:4])!r}")
        body = memoryview(data)[4:]
        fields = self._decode_as_last(body)
        if fields is not None:
            return fields
        values: list[Any] = []
        lengths: list[int] = []
        offset = 0
        try:
            for index, (kind, spec) in enumerate(self._segments):
                if kind == "run":
                    st = self._run(index, spec, offset)
                    values.extend(st.unpack_from(body, offset))
                    offset += st.size
                elif kind == "string":
                    offset += _pad(offset, 4)
                    (length,) = struct.unpack_from("<I", body, offset)
                    end = offset + 4 + length
                    if length < 1 or end > len(body):
                        raise ValueError("string runs past the message")
                    values.append(bytes(body[offset + 4:end - 1]).decode())
                    lengths.append(length - 1)
                    offset = end
                else:
                    offset += _pad(offset, 4)
                    (count,) = struct.unpack_from("<I", body, offset)
                    offset += 4
                    size = struct.calcsize(spec)
                    if count:
                        offset += _pad(offset, size)
                    values.append(struct.unpack_from(f"<{count}{spec}", body, offset))
                    lengths.append(count)
                    offset += size * count
        except struct.error as exc:
            raise ValueError(f"cut short: {exc}") from None
        layout = iter(lengths)
        self._last_layout = (self._layout(tuple(lengths)),
                             [(kind, len(spec) if kind == "run" else next(layout))
                              for kind, spec in self._segments])
        return self.Fields._make(values)

    def _decode_as_last(self, body: memoryview) -> Any:
        """The fields of ``body`` if it has the layout of the message decoded last, else None.

        Its string and sequence lengths are read with the rest and compared with that layout's:
        when they agree, every field lies where :meth:`decode`'s walk would read it (the bytes
        after the last field are ignored there too), so the values are the same.
        """
        if self._last_layout is None:
            return None
        st, plan = self._last_layout
        if len(body) < st.size:
            return None
        flat = st.unpack_from(body)
        values: list[Any] = []
        i = 0
        for kind, n in plan:
            if kind == "run":
                values.extend(flat[i:i + n])
                i += n
            elif kind == "string":
                if flat[i] != n + 1:
                    return None
                values.append(flat[i + 1][:-1].decode())
                i += 2
            else:
                if flat[i] != n:
                    return None
                values.append(flat[i + 1:i + 1 + n])
                i += 1 + n
        return self.Fields._make(values)

    def values_of(self, msg: Any) -> tuple:
        """The flattened field values of a Python message (what :meth:`encode` takes)."""
        if not isinstance(msg, self.msg_class):
            raise TypeError(f"not a {self.msg_class.__name__}: {type(msg).__name__}")
        out = []
        for path in self._paths:
            value = msg
            for part in path:
                value = getattr(value, part)
            out.append(list(value) if hasattr(value, "tolist") else value)
        return tuple(out)

    def to_message(self, values: Sequence[Any]) -> Any:
        """The Python message of these field values (what :meth:`values_of` reads back)."""
        msg = self.msg_class()
        for (*parents, last), value in zip(self._paths, values):
            target = msg
            for part in parents:
                target = getattr(target, part)
            setattr(target, last, list(value) if isinstance(value, tuple) else value)
        return msg

    def matches(self, msg: Any) -> bool:
        """True if rclpy reads this codec's bytes of ``msg`` as ``msg``, and this codec reads
        rclpy's bytes of it as its fields.

        The padding is not compared: rclpy leaves it as it finds it in memory, this codec writes
        zeros.
        """
        from rclpy.serialization import deserialize_message, serialize_message
        values = self.values_of(msg)
        try:
            ours = deserialize_message(self.encode(values), self.msg_class)
            theirs = self.decode(serialize_message(msg))
        except Exception:  # noqa: BLE001 - any failure to read the other's bytes is a mismatch
            return False
        return ours == msg and _plain(theirs) == _plain(values)


def checked_codec(msg_class: type, sample: Any) -> Codec:
    """A codec of ``msg_class`` that packs and unpacks itself if it :meth:`~Codec.matches` rclpy on
    ``sample``, and otherwise goes through rclpy's messages."""
    codec = Codec(msg_class)
    codec.fast = codec.matches(sample)
    return codec


def _plain(values: Sequence[Any]) -> tuple:
    """Field values with every sequence a list (tuples, arrays and lists compare equal)."""
    return tuple(list(v) if isinstance(v, (list, tuple)) or hasattr(v, "tolist") else v
                 for v in values)


def _path(msg_class: type, flat: str) -> list[str]:
    """The attribute path of a flattened field name (``header_stamp_sec`` -> header, stamp,
    sec)."""
    fields = msg_class.get_fields_and_field_types()
    if flat in fields:
        return [flat]
    for name, ros_type in fields.items():
        if flat.startswith(name + "_") and "/" in ros_type:
            package, type_name = ros_type.split("/")
            nested = getattr(importlib.import_module(f"{package}.msg"), type_name)
            return [name, *_path(nested, flat[len(name) + 1:])]
    raise KeyError(flat)
