"""The benchmark's bookkeeping that needs no ROS graph."""
from pathlib import Path

import pytest

from drill_bringup import bench


def test_a_live_run_whose_view_heard_no_state_is_repeated_once_and_said(monkeypatch, tmp_path):
    calls = []

    def fake_rate(log_dir: Path, steps: int, tag: str = "", live: str = "") -> float:
        calls.append(tag)
        if tag == "_client0":
            raise bench.ViewHeardNoStates("the view sent on 0 states and 115 commands of 301")
        return 1000.0

    monkeypatch.setattr(bench, "_lockstep_rate", fake_rate)
    r = bench.bench_live(True, tmp_path)
    assert calls == ["_without0", "_idle0", "_client0", "_client0_again"]
    assert r["repeated"] == ["client 0: the view sent on 0 states and 115 commands of 301"]
    assert r["cost_client"] == 0.0


def test_a_second_failure_is_not_repeated(monkeypatch, tmp_path):
    def fake_rate(log_dir: Path, steps: int, tag: str = "", live: str = "") -> float:
        if live == "client":
            raise bench.ViewHeardNoStates("no state")
        return 1000.0

    monkeypatch.setattr(bench, "_lockstep_rate", fake_rate)
    with pytest.raises(bench.ViewHeardNoStates):
        bench.bench_live(True, tmp_path)
