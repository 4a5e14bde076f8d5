"""The lossy-link study's pieces that need no network namespace."""
import xml.etree.ElementTree as ET

from drill_studies.reliability import LOCKSTEP_SHORT, lossy_link_profile

NS = {"f": "http://www.eprosima.com"}


def _seconds(duration: ET.Element) -> float:
    return float(duration.findtext("f:sec", "0",
                                   NS)) + 1e-9 * float(duration.findtext("f:nanosec", "0", NS))


def test_the_lossy_link_profile_is_installed_and_a_default_profile():
    root = ET.parse(lossy_link_profile()).getroot()
    writer = root.find("f:profiles/f:data_writer", NS)
    reader = root.find("f:profiles/f:data_reader", NS)
    assert writer is not None and writer.get("is_default_profile") == "true"
    assert reader is not None and reader.get("is_default_profile") == "true"


def test_a_lost_sample_is_repaired_within_a_few_control_periods():
    # Fast DDS 3 spells its XML times in snake case; a misspelt tag is an XML error at start-up
    times = ET.parse(lossy_link_profile()).getroot().find("f:profiles/f:data_writer/f:times", NS)
    period = _seconds(times.find("f:heartbeat_period", NS))
    assert 0 < period <= 3 * LOCKSTEP_SHORT["control_period"]
