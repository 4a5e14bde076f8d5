"""rosbag2 bags in MCAP, without rosbag2_py: write, read, recover.

A bag is a folder ``<name>/`` with ``metadata.yaml`` (rosbag2 version 9,
storage ``mcap``) and ``<name>_0.mcap`` (profile ``ros2``, schemas
``ros2msg`` with every dependency, messages ``cdr``, zstd chunks, indexes).
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, IndexType, Writer

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


class BagError(RuntimeError):
    """A bag cannot be read or written; the message says why."""


def _interface_file(type_name: str, suffix: str) -> Path:
    """``share/<pkg>/msg/<Type><suffix>`` through the ament index (``pkg/Type`` or
    ``pkg/msg/Type``)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    pkg, _, name = type_name.replace("/msg/", "/").partition("/")
    try:
        return Path(get_package_share_directory(pkg)) / "msg" / f"{name}{suffix}"
    except PackageNotFoundError:
        raise BagError(
            f"message package {pkg!r} of {type_name} not found in the ament index") from None


def msg_definition_text(type_name: str) -> str:
    """Text of ``pkg/msg/Type.msg``."""
    f = _interface_file(type_name, ".msg")
    if not f.exists():
        raise BagError(f"message definition {type_name} not found ({f})")
    return f.read_text()


def type_hash(type_name: str) -> str:
    """RIHS01 type hash from the type description JSON that rosidl installs beside the .msg."""
    f = _interface_file(type_name, ".json")
    full = type_name if "/msg/" in type_name else type_name.replace("/", "/msg/", 1)
    if f.exists():
        for entry in json.loads(f.read_text()).get("type_hashes", []):
            if entry["type_name"] == full:
                return entry["hash_string"]
    return ""


def ros2msg_schema(type_name: str) -> str:
    """The ``ros2msg`` schema text: the definition, then every dependency once."""
    pkg = type_name.split("/")[0]
    main = msg_definition_text(type_name)
    seen: list[str] = []
    todo = _dependencies(main, pkg)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.append(dep)
        todo += _dependencies(msg_definition_text(dep), dep.split("/")[0])
    parts = [main.rstrip("\n")]
    for dep in seen:
        parts += [SEPARATOR, f"MSG: {dep}", msg_definition_text(dep).rstrip("\n")]
    return "\n".join(parts) + "\n"


def _dependencies(text: str, pkg: str) -> list[str]:
    deps = []
    for line in text.splitlines():
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2 or "=" in parts[1]:
            continue  # blank, comment or constant
        typ = re.sub(r"<=\d+", "", re.sub(r"\[.*?\]", "", parts[0]))
        if typ in PRIMITIVES:
            continue
        if typ == "Header":
            typ = "std_msgs/Header"
        deps.append(typ if "/" in typ else f"{pkg}/{typ}")
    return deps


@dataclass
class TopicInfo:
    """One topic of a bag: name, type, offered QoS (rosbag2's YAML), message count, channel."""

    name: str
    type: str  # pkg/msg/Type
    qos: str = "[]"
    count: int = 0
    channel_id: int = 0
    type_hash: str = ""


class BagWriter:
    """Write a rosbag2-layout MCAP bag from serialized (CDR) messages."""

    def __init__(self, folder: str | Path, metadata: dict[str, str] | None = None,
                 chunk_size: int = 256 * 1024) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise BagError(f"bag folder {self.folder} exists and is not empty")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.name = self.folder.name
        self.path = self.folder / f"{self.name}_0.mcap"
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                         index_types=IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA)
        self._w.start(profile="ros2", library="drill_tools.bag")
        self.topics: dict[str, TopicInfo] = {}
        self.first_ns: int | None = None
        self.last_ns = 0
        self.closed = False
        # always one metadata record: an empty metadata index group fails `mcap doctor`
        self.add_metadata("drill_run", {"writer": "drill_tools.bag", **(metadata or {})})

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """Store a named string map in the MCAP file (run metadata, integrity verdict)."""
        self._w.add_metadata(name, {k: str(v) for k, v in values.items()})

    def add_topic(self, name: str, type_name: str, qos_yaml: str = "[]") -> None:
        """Register a topic (its ros2msg schema and channel, rosbag2's QoS YAML) before writing to
        it."""
        type_name = type_name if "/msg/" in type_name else type_name.replace("/", "/msg/", 1)
        schema_id = self._w.register_schema(type_name, "ros2msg",
                                            ros2msg_schema(type_name).encode())
        cid = self._w.register_channel(name, "cdr", schema_id, {"offered_qos_profiles": qos_yaml})
        self.topics[name] = TopicInfo(name, type_name, qos_yaml, 0, cid, type_hash(type_name))

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one serialized message of ``topic`` at ``log_time_ns`` (publish time: the same by
        default)."""
        t = self.topics[topic]
        self._w.add_message(t.channel_id, log_time_ns, data, publish_time_ns or log_time_ns,
                            t.count)
        t.count += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns, log_time_ns)
        self.last_ns = max(self.last_ns, log_time_ns)

    def close(self, custom_data: dict[str, str] | None = None) -> Path:
        """Finish the MCAP file and write ``metadata.yaml``.

        Raises
        ------
        OSError
            The file could not be finished (a full disk): ``metadata.yaml`` is still attempted,
            and the messages written so far are recoverable with :func:`recover`.
        """
        if not self.closed:
            self.closed = True
            try:
                self._w.finish()
            finally:
                try:
                    self._f.close()
                finally:
                    write_metadata(self.folder, list(self.topics.values()), self.first_ns or 0,
                                   self.last_ns, custom_data)
        return self.folder


def write_metadata(folder: Path, topics: list[TopicInfo], first_ns: int, last_ns: int,
                   custom_data: dict[str, str] | None = None) -> Path:
    """Write rosbag2's ``metadata.yaml`` (version 9, MCAP storage) of a bag folder; return its
    path."""
    name = folder.name
    total = sum(t.count for t in topics)
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, last_ns - first_ns)},
        "starting_time": {"nanoseconds_since_epoch": first_ns},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos,
                                "type_description_hash": t.type_hash}, "message_count": t.count}
                                for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f"{name}_0.mcap"],
        "files": [{"path": f"{name}_0.mcap",
                   "starting_time": {"nanoseconds_since_epoch": first_ns}, "duration": {
                       "nanoseconds": max(0, last_ns - first_ns)}, "message_count": total}],
        "custom_data": dict(custom_data or {}),
        "ros_distro": "kilted",
    }
    path = folder / "metadata.yaml"
    path.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    return path


def mcap_file(bag: str | Path) -> Path:
    """The MCAP file of a bag (a folder, or the file itself)."""
    bag = Path(bag)
    if bag.is_file():
        return bag
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagError(f"no .mcap file in {bag}")
    return files[0]


#: the message type each drill topic must have in a bag (what the tools decode it as)
SCHEMAS = {"/drill/state": "drill_msgs/msg/DrillState",
           "/drill/torque_cmd": "drill_msgs/msg/TorqueCommand",
           "/drill/run_status": "drill_msgs/msg/RunStatus", "/clock": "rosgraph_msgs/msg/Clock",
           "/drill/surface": "drill_msgs/msg/SurfaceMeasurement",
           "/drill/telemetry": "drill_msgs/msg/TelemetryFrame",
           "/drill/state_estimate": "drill_msgs/msg/DrillState",
           "/drill/state_estimate/uncertainty": "drill_msgs/msg/EstimateUncertainty"}


def read_messages(bag: str | Path,
                  topics: list[str] | None = None) -> Iterator[tuple[str, Any, int]]:
    """(topic, decoded message, log time ns) in log-time order, via mcap-ros2-support."""
    from mcap_ros2.decoder import DecoderFactory
    path = mcap_file(bag)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            checked: set[int] = set()

            def check(schema: Schema | None, channel: Channel) -> None:
                expected = SCHEMAS.get(channel.topic)
                if expected is not None and (schema is None or schema.name != expected):
                    raise BagError(f"{path}: {channel.topic} holds "
                                   f"{schema.name if schema else 'no schema'}, not {expected}: "
                                   "not a drill-string run's record")
                checked.add(channel.id)
            summary = reader.get_summary()  # None for a file without a summary (truncated)
            for channel in (summary.channels.values() if summary else ()):
                check(summary.schemas.get(channel.schema_id), channel)
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
                if channel.id not in checked:
                    check(schema, channel)
                yield channel.topic, decoded, message.log_time
    except BagError:
        raise
    except Exception as exc:  # truncated or corrupt file
        raise BagError(f"cannot read {path}: {exc} (a recorder killed mid-run? "
                       f"run: ros2 run drill_tools bag_recover {Path(bag)})") from exc


def read_raw(bag: str | Path, topics: list[str] | None = None,
             types: dict[str, Any] | None = None) -> list[tuple[int, str, bytes]]:
    """(log time ns, topic, stored CDR bytes) in log-time order, checked before anything is sent
    on.

    Parameters
    ----------
    bag : path
    topics : list of str, optional
        Topics to read (default: all).
    types : dict of topic -> message class, optional
        Topics whose messages must be of that type: the stored schema name, the ``cdr``
        encoding and every message's bytes are checked (a message that does not decode
        as its type is refused, not sent on to a node that would fail on it).

    Raises
    ------
    BagError
        One line: unreadable file, another schema or encoding, bytes that do not decode.
    """
    from rclpy.serialization import deserialize_message
    types = types or {}
    out = []
    path = mcap_file(bag)
    try:
        with open(path, "rb") as f:
            for schema, ch, msg in make_reader(f).iter_messages(topics=topics,
                                                                log_time_order=True):
                typ = types.get(ch.topic)
                if typ is not None:
                    name = f"{typ.__module__.split('.')[0]}/msg/{typ.__name__}"
                    if schema is None or schema.name != name or ch.message_encoding != "cdr":
                        raise BagError(f"{path}: {ch.topic} holds "
                                       f"{schema.name if schema else 'no schema'} "
                                       f"({ch.message_encoding}), not {name} (cdr)")
                    try:
                        deserialize_message(msg.data, typ)
                    except Exception as exc:
                        raise BagError(f"{path}: a {ch.topic} message at log time {msg.log_time} "
                                       f"ns does not decode as {name}: {exc}") from None
                out.append((msg.log_time, ch.topic, msg.data))
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"cannot read {path}: {exc} (truncated? try: ros2 run drill_tools "
                       f"bag_recover {Path(bag)})") from exc
    return out


def read_run_metadata(bag: str | Path, name: str = "drill_run") -> dict[str, str]:
    """A named metadata record of the bag ({} if it has none)."""
    path = mcap_file(bag)
    try:
        with open(path, "rb") as f:
            for m in make_reader(f).iter_metadata():
                if m.name == name:
                    return dict(m.metadata)
    except Exception as exc:  # zero-byte, truncated or not an MCAP file
        raise BagError(f"cannot read {path}: {exc} (not an MCAP file, or truncated? "
                       f"try: ros2 run drill_tools bag_recover {Path(bag)})") from exc
    return {}


def read_integrity(bag: str | Path) -> dict[str, Any]:
    """The recorder's verdict on the record (``{}`` for bags written before it existed)."""
    return {k: json.loads(v) for k, v in read_run_metadata(bag, "drill_integrity").items()}


def run_verdict(bag: str | Path, state_sequences: "list[int] | None" = None) -> tuple[str, str]:
    """A recorded run's status and why: from its last RunStatus and the recorder's verdict, never a
    default.

    Parameters
    ----------
    bag : path
    state_sequences : list of int, optional
        The recorded states' sequence numbers (read from the bag if not given).

    Returns
    -------
    status : str
        ``completed`` (the plant said so and nothing is missing), ``failed`` or ``stopped`` (the
        plant said so), ``faulted`` (another node published ``/clock`` during the run), or
        ``incomplete`` (states missing, the recorder's verdict says the record
        is incomplete, or the record ends before the plant's final status: a recovered bag).
    reason : str
        Empty for ``completed``.
    """
    from .integrity import RUN_STATES
    status_msgs = [m for _t, m, _ in read_messages(bag, ["/drill/run_status"])]
    if state_sequences is None:
        state_sequences = [m.sequence for _t, m, _ in read_messages(bag, ["/drill/state"])]
    seqs = sorted(set(state_sequences))
    gaps = seqs[-1] - seqs[0] + 1 - len(seqs) if seqs else 0
    integrity = read_integrity(bag)
    final = status_msgs[-1] if status_msgs else None
    if final is not None and final.state in (3, 4):  # FAILED, STOPPED
        return RUN_STATES[final.state], final.reason or RUN_STATES[final.state]
    if integrity.get("foreign_clock_states"):
        return "faulted", (f"{integrity['foreign_clock_states']} states flagged "
                           "FAULT_FOREIGN_CLOCK: a node other than the plant published /clock "
                           "during the run")
    problems = list(integrity.get("problems", [])) if integrity.get("complete",
                                                                    True) is False else []
    if gaps and not problems:
        problems.append(f"{gaps} state(s) missing in the record")
    if final is None:
        problems.append("no run status recorded: whether the plant completed the run is unknown")
    elif final.state != 2:
        problems.append("the record ends while the run was "
                        f"{RUN_STATES.get(final.state, final.state)} (the plant's final status is "
                        "not in it: a recovered bag?)")
    elif seqs and final.last_sequence > seqs[-1]:
        problems.append(f"the plant published up to state {final.last_sequence}, the record ends "
                        f"at {seqs[-1]}")
    if problems:
        return "incomplete", "; ".join(problems)
    return "completed", ""


def recover(bag: str | Path, out: str | Path | None = None) -> tuple[Path, int]:
    """Rebuild a readable bag from a truncated MCAP: every complete record is kept.

    Returns the recovered bag folder and the number of messages saved.
    """
    src = mcap_file(bag)
    folder = Path(out) if out else src.parent.with_name(src.parent.name + "_recovered")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    writer: BagWriter | None = None
    id_map: dict[int, str] = {}
    count = 0
    run_meta: dict[str, str] = {}
    with open(src, "rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False).records:
                if isinstance(rec, Metadata) and rec.name == "drill_run":
                    run_meta = dict(rec.metadata)
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        continue
                    if writer is None:
                        writer = BagWriter(folder,
                                           metadata={**run_meta, "recovered_from": str(src)})
                    if rec.channel_id not in id_map:
                        writer.add_topic(ch.topic, schemas[ch.schema_id].name,
                                         ch.metadata.get("offered_qos_profiles", "[]"))
                        id_map[rec.channel_id] = ch.topic
                    writer.write(ch.topic, rec.data, rec.log_time, rec.publish_time)
                    count += 1
        except Exception:  # the truncated tail: keep what was complete
            pass
    if writer is None:
        raise BagError(f"nothing recoverable in {src}")
    writer.close()
    return folder, count


def bag_summary(bag: str | Path) -> dict[str, Any]:
    """Message counts of a bag from its ``metadata.yaml``: in all and per topic."""
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {"messages": meta["message_count"],
            "topics": {t["topic_metadata"]["name"]: t["message_count"]
                       for t in meta["topics_with_message_count"]},
                       "duration_s": meta["duration"]["nanoseconds"] * 1e-9}
