"""Runs whose laws have no compiled kernel (plugin laws): sampled from Python through the same
cycle.

The batched closed loop (:mod:`drill_plant.closed_loop`) runs laws with a kernel inside its
compiled cycle. A law written in Python only (a plugin law, ``KERNEL = None``) is run here
instead: the same :class:`~drill_plant.closed_loop.ClosedLoop` cycle (WOB events, drive limits,
actuator delay, records, divergence), with the torque set from Python at every control instant
by a :class:`drill_controller.supervisor.Supervisor` that activates the spec's laws on its
timeline (reset from the measurement and the torque acting: bumpless). The offline scenario
runner and the atlas take this path for such laws; it costs a Python call per law per control
period (docs/controller_contract.md, "Plugin laws", gives its speed).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from drill_plant.closed_loop import ClosedLoop, LoopSpec, period_index
from drill_plant.run_result import RunResult
from drill_plant.timebase import wire_time

from .base import Measurement
from .constant import ConstantTorque
from .supervisor import Supervisor


def needs_sampling(spec: LoopSpec) -> bool:
    """Some law of ``spec`` has no compiled kernel."""
    return any(getattr(law, "KERNEL", None) is None for law in spec.laws)


def run_sampled_spec(spec: LoopSpec, duration: float, control_period: float,
                     step: float | None = None, record_every: int = 1,
                     sensing: Any = None) -> RunResult:
    """One run of ``spec`` with its laws sampled from Python (any law, kernel or not).

    Parameters
    ----------
    spec : LoopSpec
        The run: true string, laws (slots), activations, WOB steps, drive limits, delay.
    duration, control_period : float [s]
    step : float, optional
        Largest integration step [s].
    record_every : int
        Keep every R-th control period in the result.
    sensing : drill_controller.sensing.SensingChain, optional
        What the laws are given: by default the true state; with a chain, its estimate from the
        surface sensors and the telemetry (the chain keeps the estimates beside the truth).

    Returns
    -------
    RunResult
        As :func:`drill_plant.closed_loop.run_batch` gives for the same spec (``active`` names
        the law in charge; ``diagnostics`` its sliding surface, equivalent and switching parts).
    """
    names = [law.name for law in spec.laws]
    supervisor = Supervisor(dict(zip(names, spec.laws)))
    starts = sorted((period_index(t, control_period), slot) for t, slot in spec.activations)
    if step is not None:
        step = min(step, control_period)  # as run_batch and simulate take it
    # the cycle's own law slot holds nothing: the torque comes from Python every period
    loop = ClosedLoop([dataclasses.replace(spec, laws=[ConstantTorque(torque=0.0)],
                                           activations=())], control_period, step)
    n_periods = int(round(duration / control_period))
    nb = loop.n_bodies
    active = np.full(n_periods + 1, "", dtype=object)
    diag = {k: np.zeros(n_periods + 1) for k in ("sliding_surface", "equivalent", "switching")}
    held = [float(spec.initial_torque)]

    def torque(k: int, x: np.ndarray) -> np.ndarray:
        slot = next((s for i, s in reversed(starts) if i <= k), None)
        if slot is None:
            return np.array([held[0]])
        # the time a node reads from the state's stamp, so a law's integrals match the graph's bit
        # for bit
        m = Measurement(wire_time(k * control_period), x[0, :nb].copy(), x[0, nb:2 * nb].copy(),
                        float(loop.applied[0]))
        if sensing is not None:
            m = sensing.measurement(k, m)
        cmd, _ = supervisor.step(names[slot], m)
        if k <= n_periods:
            active[k] = names[slot]
            for key, value in cmd.diagnostics().items():
                diag[key][k] = value
        held[0] = cmd.torque if math.isfinite(cmd.torque) else held[0]
        return np.array([held[0]])

    run = loop.run_sampled(torque, n_periods).run(0)
    rows = len(run.time)
    run.active = active[:rows]
    run.diagnostics = {k: v[:rows] for k, v in diag.items()}
    if record_every > 1:
        run = _every(run, record_every)
    return run


def _every(run: RunResult, r: int) -> RunResult:
    """Every r-th row of a run."""
    changes = {}
    for f in dataclasses.fields(run):
        value = getattr(run, f.name)
        if isinstance(value, np.ndarray) and value.ndim >= 1 and len(value) == len(run.time):
            changes[f.name] = value[::r]
    changes["diagnostics"] = {k: v[::r] for k, v in run.diagnostics.items()}
    return dataclasses.replace(run, **changes)
