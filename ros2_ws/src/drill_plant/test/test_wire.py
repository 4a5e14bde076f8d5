"""drill_plant.wire: the codec's bytes are rclpy's, both ways, for the messages of the lockstep
path; a codec that disagrees goes through rclpy's messages."""
import math
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Time
from drill_msgs.msg import DrillState, SurfaceMeasurement, TorqueCommand
from rosgraph_msgs.msg import Clock

from drill_plant.wire import ENCAPSULATION, MAX_LAYOUTS, Codec, checked_codec

NAMES = ["", "a", "smc3", "constant", "é", "pid_7", "x" * 13, "контроллер"]


def _state(rng: random.Random) -> DrillState:
    msg = DrillState()
    msg.header.stamp.sec = rng.randint(-2 ** 31, 2 ** 31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 2 ** 32 - 1)
    msg.header.frame_id = rng.choice(NAMES)
    msg.sequence = rng.randint(0, 2 ** 64 - 1)
    msg.angles = [rng.uniform(-1e6, 1e6) for _ in range(rng.randint(0, 7))]
    msg.velocities = [rng.uniform(-1e3, 1e3) for _ in range(rng.randint(0, 7))]
    for name in ("table_speed", "bit_speed", "bit_torque", "weight_on_bit", "commanded_torque",
                 "applied_torque"):
        setattr(msg, name, rng.choice([0.0, -0.0, math.inf, -1e-300, rng.gauss(0, 1e4)]))
    msg.friction_phase = rng.randint(0, 255)
    msg.active_controller = rng.choice(NAMES)
    msg.faults = rng.randint(0, 2 ** 32 - 1)
    return msg


def _command(rng: random.Random) -> TorqueCommand:
    msg = TorqueCommand(state_sequence=rng.randint(0, 2 ** 64 - 1), torque=rng.gauss(0, 1e4),
                        controller=rng.choice(NAMES), sliding_surface=rng.gauss(0, 1),
                        equivalent_torque=rng.gauss(0, 1), switching_torque=-math.inf,
                        input_rejected=rng.random() < 0.5)
    msg.header.stamp.sec, msg.header.stamp.nanosec = rng.randint(0, 99), rng.randint(0, 10 ** 9)
    msg.header.frame_id = rng.choice(NAMES)
    return msg


@pytest.mark.parametrize("msg_class, make", [(DrillState, _state), (TorqueCommand, _command)])
def test_the_codec_writes_and_reads_what_rclpy_does(msg_class, make):
    rng = random.Random(27)
    codec = Codec(msg_class)
    for _ in range(300):
        msg = make(rng)
        values = codec.values_of(msg)
        # rclpy reads our bytes as the message, and we read rclpy's as its fields
        assert deserialize_message(codec.encode(values), msg_class) == msg
        assert codec.to_message(codec.decode(serialize_message(msg))) == msg
        assert codec.matches(msg)
        # rclpy's bytes may end in up to 8 bytes of padding; ours end with the last field
        ours, theirs = codec.encode(values), serialize_message(msg)
        assert ours[:4] == ENCAPSULATION and len(ours) <= len(theirs) <= len(ours) + 8


def test_a_field_is_named_by_its_path_in_the_message():
    codec = Codec(DrillState)
    assert codec.Fields._fields[:4] == ("header_stamp_sec", "header_stamp_nanosec",
                                        "header_frame_id", "sequence")
    assert set(codec.Fields._fields) >= {"bit_speed", "weight_on_bit", "active_controller"}
    msg = DrillState(sequence=5, bit_speed=2.5, active_controller="smc1")
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 250_000_000
    fields = codec.decode(serialize_message(msg))
    assert (fields.header_stamp_sec, fields.header_stamp_nanosec, fields.sequence,
            fields.bit_speed, fields.active_controller) == (3, 250_000_000, 5, 2.5, "smc1")


def test_bytes_that_are_not_the_message_are_refused_with_a_value_error():
    codec = Codec(TorqueCommand)
    data = serialize_message(TorqueCommand(controller="smc3", torque=1.0))
    for bad in (b"", data[:3], b"\x01\x00\x00\x00" + data[4:], data[:len(data) // 2],
                data[:12] + b"\xff\xff\xff\x7f" + data[16:]):
        with pytest.raises(ValueError):
            codec.decode(bad)


def test_a_codec_that_disagrees_with_rclpy_goes_through_rclpys_messages(monkeypatch):
    # a codec whose layout is wrong for the wire (here: big-endian runs) is found out by the check
    # and falls back to rclpy: same fields, same bytes as rclpy writes
    sample = DrillState(sequence=9, angles=[1.0, 2.0], active_controller="smc3")
    layout = Codec._message_struct
    monkeypatch.setattr(Codec, "_message_struct",
                        lambda self, lengths: _big_endian(layout(self, lengths)))
    codec = checked_codec(DrillState, sample)
    assert not codec.fast
    values = codec.values_of(sample)
    assert codec.encode(values) == serialize_message(sample)
    assert codec.decode(serialize_message(sample)) == codec.Fields._make(values)
    with pytest.raises(ValueError):
        codec.decode(b"\x00\x01\x00\x00\x01")


def test_a_codec_that_agrees_packs_itself():
    assert checked_codec(DrillState, DrillState(angles=[0.5], active_controller="a")).fast
    assert checked_codec(TorqueCommand, TorqueCommand(controller="smc3")).fast


def test_the_layouts_kept_are_bounded():
    codec = Codec(SurfaceMeasurement)
    for n in range(3 * MAX_LAYOUTS):
        msg = SurfaceMeasurement(active_controller="c" * n)
        assert deserialize_message(codec.encode(codec.values_of(msg)), SurfaceMeasurement) == msg
    assert len(codec._messages) <= MAX_LAYOUTS


def test_a_message_of_a_nested_message_only_flattens():
    codec = Codec(Clock)
    assert codec.Fields._fields == ("clock_sec", "clock_nanosec")
    msg = Clock(clock=Time(sec=4, nanosec=7))
    assert deserialize_message(codec.encode((4, 7)), Clock) == msg
    with pytest.raises(TypeError):
        codec.values_of(Time())


def _big_endian(st):
    import struct
    return struct.Struct(">" + st.format[1:])


def _decoded(codec: Codec, data: bytes) -> str:
    """What ``codec`` reads from ``data``, as text (a NaN is equal to itself there, -0.0 is not
    0.0), or the error it raises."""
    try:
        return repr(codec.decode(data))
    except ValueError as exc:
        return repr(exc)


@pytest.mark.parametrize("msg_class, make", [(DrillState, _state), (TorqueCommand, _command)])
def test_a_message_of_the_last_layout_is_read_as_the_full_walk_reads_it(msg_class, make):
    # the one-struct read of a message laid out as the last one (the stream's usual case) gives
    # what the field-by-field walk of a codec that has read nothing gives: for the same layout,
    # another one, any flipped byte, cut short or with bytes after the last field
    rng = random.Random(5)
    for _ in range(40):
        primer, msg = make(rng), make(rng)
        data = serialize_message(msg)
        variants = [data, data[:-1], data + b"\x00" * 9, serialize_message(primer)]
        for _ in range(30):
            at = rng.randrange(4, len(data))
            flipped = data[at] ^ (1 << rng.randrange(8))
            variants.append(data[:at] + bytes([flipped]) + data[at + 1:])
        for variant in variants:
            primed = Codec(msg_class)
            primed.decode(serialize_message(primer))
            assert _decoded(primed, variant) == _decoded(Codec(msg_class), variant)
    # and the one-struct read is what a stream of one layout takes
    codec = Codec(msg_class)
    msg = make(rng)
    codec.decode(serialize_message(msg))
    fields = codec._decode_as_last(memoryview(serialize_message(msg))[4:])
    assert fields is not None and codec.to_message(fields) == msg
