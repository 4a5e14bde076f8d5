"""The graph benchmark's bookkeeping that needs no ROS graph."""
from pathlib import Path

import pytest

from drill_studies import bench_graph as bench


def test_a_live_run_whose_view_heard_no_state_fails_the_benchmark(monkeypatch, tmp_path):
    calls = []

    def fake_rate(log_dir: Path, steps: int, tag: str = "", live: str = "",
                  cpu: dict | None = None) -> float:
        calls.append(tag)
        if live == "client":
            raise bench.ViewHeardNoStates("the view sent on 0 states and 115 commands of 301")
        return 1000.0

    monkeypatch.setattr(bench, "_lockstep_rate", fake_rate)
    with pytest.raises(bench.ViewHeardNoStates):
        bench.bench_live(True, tmp_path)
    # not run again: a lost stream is a failure
    assert calls == ["_without0", "_idle0", "_client0"]


def test_live_costs_are_relative_to_the_loop_without_the_view(monkeypatch, tmp_path):
    rates = {"": 1000.0, "idle": 990.0, "client": 800.0}
    used = {"": 0.0, "idle": 0.05, "client": 0.3}  # the view's CPU time [s] over a 2 s run

    def fake_rate(log_dir, steps, tag="", live="", cpu=None):
        cpu.update({"bench": 0.1, "wall": 2.0}, **({"live": used[live]} if live else {}))
        return rates[live]
    monkeypatch.setattr(bench, "_lockstep_rate", fake_rate)
    r = bench.bench_live(True, tmp_path)
    assert r["cost_idle"] == pytest.approx(0.01)
    assert r["cost_client"] == pytest.approx(0.2)
    # each process's CPU time as a share of a core over the run, per mode
    assert r["cpu_share"] == pytest.approx({"live_idle": 0.025, "live_client": 0.15,
                                            "bench_without": 0.05, "bench_idle": 0.05,
                                            "bench_client": 0.05})


def test_the_history_keeps_every_run_and_starts_from_results_kept_without_one(tmp_path):
    import json

    from drill_studies.bench import HISTORY_COLUMNS, HISTORY_EXTRA, TARGETS, _history
    old = {"machine": {"date": "2026-12-15 16:42:19"}, "lockstep": {"ratio": 0.78}}
    path = tmp_path / "benchmarks.json"
    path.write_text(json.dumps(old))
    now = {"machine": {"date": "2026-12-18 12:00:00"},
           "lockstep": {"ratio": 0.81, "ratio_wait_set": 0.74}}
    history = _history(path, now, ["lockstep"], False)
    assert [h["date"] for h in history] == ["2026-12-15 16:42:19", "2026-12-18 12:00:00"]
    assert history[0]["figures"] == {"lockstep / ping-pong": 0.78}
    # "ratio" is the one against the executor's ping-pong, under the name it always had
    assert history[1]["figures"] == {"lockstep / ping-pong": 0.81,
                                     "lockstep / ping-pong (both waiting on a wait set)": 0.74}
    assert history[1]["stages"] == ["lockstep"] and history[0]["git_revision"] is None
    assert history[0]["stages"] == ["not recorded"]
    # the next run appends to what the JSON holds
    path.write_text(json.dumps({**now, "history": history}))
    assert len(_history(path, now, ["lockstep"], False)) == 3
    names = {t[0] for t in [*TARGETS, *HISTORY_EXTRA]}
    assert {name for _, name in HISTORY_COLUMNS} <= names
