import pytest
import yaml
from rclpy.serialization import serialize_message

from drill_tools.bag import BagError, BagWriter, read_messages, recover, ros2msg_schema, type_hash
from drill_msgs.msg import DrillState


def test_schema_has_every_dependency_once():
    text = ros2msg_schema("drill_msgs/msg/DrillState")
    assert text.startswith("# State of the simulated drill-string")
    assert (text.count("MSG: std_msgs/Header") == 1
            and text.count("MSG: builtin_interfaces/Time") == 1)
    assert "=" * 80 in text
    assert type_hash("drill_msgs/msg/DrillState").startswith("RIHS01_")


def write_bag(folder, n=200, chunk=4096):
    w = BagWriter(folder, metadata={"scenario": "{}"}, chunk_size=chunk)
    w.add_topic("/drill/state", "drill_msgs/msg/DrillState")
    for k in range(n):
        w.write("/drill/state", serialize_message(DrillState(
            sequence=k, angles=[0.0] * 4, velocities=[1.0] * 4)), 1_000_000_000 + k * 10_000_000)
    return w


def test_round_trip_and_metadata(tmp_path):
    folder = write_bag(tmp_path / "b").close()
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["message_count"] == 200
    topic_metadata = meta["topics_with_message_count"][0]["topic_metadata"]
    assert topic_metadata["type_description_hash"].startswith("RIHS01_")
    seqs = [m.sequence for _, m, _ in read_messages(folder)]
    assert seqs == list(range(200))
    with pytest.raises(BagError, match="not empty"):
        BagWriter(folder)


def test_truncated_bag_is_reported_and_recovered(tmp_path):
    folder = write_bag(tmp_path / "t").close()
    f = folder / "t_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match="bag_recover"):
        list(read_messages(folder))
    out, count = recover(folder, tmp_path / "rec")
    seqs = [m.sequence for _, m, _ in read_messages(out)]
    assert 0 < count == len(seqs) < 200 and seqs == list(range(len(seqs)))
