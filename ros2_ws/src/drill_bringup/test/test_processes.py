"""Process helpers: executables through the ament index, stale shared memory."""
import mmap

import pytest

from drill_bringup import processes


def test_unknown_executables_are_named():
    with pytest.raises(processes.ExecutableNotFound, match="no executable 'nosuch'"):
        processes.find_executable("drill_plant", "nosuch")
    with pytest.raises(processes.ExecutableNotFound, match="not found in the ament index"):
        processes.find_executable("no_such_package", "plant")


def test_stale_fast_dds_files_go_and_mapped_ones_stay(tmp_path):
    for name in ("fastdds_port7002", "sem.fastdds_port7002_mutex", "fastdds_port7000",
                 "fastdds_port7000_el", "fastdds_0123abcd", "fastdds_0123abcd_el", "other_file"):
        (tmp_path / name).write_bytes(b"\0" * 4096)
    # a live participant maps its port: this process maps fastdds_port7000 for the test
    with open(tmp_path / "fastdds_port7000", "r+b") as f, mmap.mmap(f.fileno(), 4096):
        removed = processes.remove_stale_shared_memory(tmp_path)
    assert sorted(removed) == ["fastdds_0123abcd", "fastdds_0123abcd_el", "fastdds_port7002",
                               "sem.fastdds_port7002_mutex"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fastdds_port7000",
                                                          "fastdds_port7000_el", "other_file"]
