"""Realtime options: validated in one line, applied or refused with a line each."""
import gc
import os

import pytest

from drill_plant.realtime_options import (RealtimeOptionError, apply_realtime_options,
                                          check_realtime_options)


@pytest.mark.parametrize("args, match", [(([99], 0, "default"), "not on this machine"),
                                         (([], 100, "default"), "realtime_priority"),
                                         (([], 0, "sometimes"), "gc must be one of")])
def test_a_bad_option_is_refused_naming_it(args, match):
    with pytest.raises(RealtimeOptionError, match=match):
        check_realtime_options(*args)


def test_off_by_default_does_nothing():
    assert apply_realtime_options([], 0, "default") == ([], [])


def test_affinity_and_gc_are_applied_and_said(monkeypatch):
    before = os.sched_getaffinity(0)
    calls = []
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    monkeypatch.setattr(gc, "disable", lambda: calls.append("disable"))
    try:
        applied, refused = apply_realtime_options([0], 0, "freeze")
        assert os.sched_getaffinity(0) == {0} and not refused
        assert applied[0] == "CPU affinity [0]" and applied[1].startswith("gc frozen")
        applied, _ = apply_realtime_options([], 0, "off")
        assert applied == ["automatic gc off for the run"] and calls == ["freeze", "disable"]
    finally:
        os.sched_setaffinity(0, before)


def test_a_refused_priority_is_a_line_and_the_run_goes_on(monkeypatch):
    def refuse(*_):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    applied, refused = apply_realtime_options([], 50, "default")
    assert applied == [] and len(refused) == 1
    assert "realtime_priority 50 refused (Operation not permitted" in refused[0]
