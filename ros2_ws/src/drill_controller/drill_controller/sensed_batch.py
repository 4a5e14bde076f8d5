"""Runs whose laws read a rig's sensing (surface sensors, telemetry, an observer), batched (no
ROS).

:func:`drill_controller.sampled.run_sampled_spec` with a
:class:`~drill_controller.sensing.SensingChain` runs one such run: at every control instant the
sensors read the true state, the link releases the frames due, the observer estimates and the law
is given the table as read and the rest as estimated. :func:`run_sensed_batch` runs many at
once with the same semantics: runs whose chains are the same (sensing settings, the nominal string
the observer knows, the first activation instant) share the sensors' noise draws, the link's
frame schedule and the observer's covariance
(:class:`~drill_controller.observer_batch.BatchObserver`), and each instant is one compiled call
for every run: the sensors' readings, the downhole tool's sample, the observer's pass and the laws
(``drill_plant._hybrid_core.sensed_step``, with the law kernels a controller node runs). What stays
per run is its true string, its state estimate and its law's state.

The results are those of :func:`run_sampled_spec` for each run to rounding (the filter's products
are summed in another order; tested). A run the shared covariance cannot follow (its filter
diverged and the one-run filter would restart it, or a reading was not finite) is run again alone
through :func:`run_sampled_spec`. Plugin laws (no kernel) and runs without an observer take that
path from the start. The chains' estimate logs are not kept on the batched path.
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from drill_plant.closed_loop import (LAW_PARAM_SIZE, LAW_STATE_SIZE, ClosedLoop, LoopSpec,
                                     period_index, require_core)
from drill_plant.run_result import RunResult
from drill_plant.telemetry import TelemetryLink
from drill_plant.timebase import wire_time

from .constant import ConstantTorque
from .observer_batch import BatchObserver
from .sampled import _every, needs_sampling, run_sampled_spec
from .sensing import SensingChain


#: the observer gains of recent groups, by share key and length: the next chunk of an atlas cell
#: replays them instead of computing the covariance again (the same gains, bit for bit)
_PLANS: dict = {}
PLANS_KEPT = 4


def _starts(spec: LoopSpec, control_period: float) -> list[tuple[int, int]]:
    return sorted((period_index(t, control_period), slot) for t, slot in spec.activations)


def share_key(spec: LoopSpec, chain: SensingChain | None, control_period: float):
    """What runs must have in common to share one filter (None: the run goes alone)."""
    if chain is None or chain.observer is None or needs_sampling(spec) or not spec.activations:
        return None
    link = chain.sensing.link()
    if link.mode != "none" and [f.name for f in link.fields] != ["bit_speed"]:
        return None  # frames of other quantities: the one-run path says what it makes of them
    return (repr(chain.sensing), repr(chain.known), chain.control_period, control_period,
            _starts(spec, control_period)[0][0])


def run_sensed_batch(specs: Sequence[LoopSpec], chains: Sequence[SensingChain | None],
                     duration: float, control_period: float, step: float | None = None,
                     record_every: int = 1) -> list[RunResult]:
    """Each run of ``specs`` on what its chain gives its laws, as :func:`run_sampled_spec` gives
    it.

    Parameters
    ----------
    specs : sequence of LoopSpec
        The runs (one number of bodies).
    chains : sequence of SensingChain or None
        Each run's sensing (None: the true state); a chain is read for its settings, not stepped.
    duration, control_period : float [s]
    step : float, optional
        Largest integration step [s].
    record_every : int
        Keep every R-th control period in the results.

    Returns
    -------
    list of RunResult
        In the order of ``specs``.
    """
    if len(specs) != len(chains):
        raise ValueError(f"{len(specs)} specs and {len(chains)} chains")
    results: list[RunResult | None] = [None] * len(specs)
    groups: dict = {}
    for i, (spec, chain) in enumerate(zip(specs, chains)):
        key = share_key(spec, chain, control_period)
        if key is None:
            results[i] = run_sampled_spec(spec, duration, control_period, step, record_every,
                                          sensing=chain)
        else:
            groups.setdefault(key, []).append(i)
    for idx in groups.values():
        runs, alone = _run_group([specs[i] for i in idx], chains[idx[0]], duration, control_period,
                                 step, record_every)
        for j, i in enumerate(idx):
            results[i] = run_sampled_spec(specs[i], duration, control_period, step, record_every,
                                          sensing=chains[i]) if alone[j] else runs[j]
    return results


def _run_group(specs: list[LoopSpec], chain: SensingChain, duration: float, control_period: float,
               step: float | None, record_every: int) -> tuple[list[RunResult], np.ndarray]:
    """The runs of one share key: their results, and which of them must be run alone."""
    core = require_core()
    if step is not None:
        step = min(step, control_period)  # as run_sampled_spec takes it
    b = len(specs)
    loop = ClosedLoop([dataclasses.replace(s, laws=[ConstantTorque(torque=0.0)], activations=())
                       for s in specs], control_period, step)
    n_periods = int(round(duration / control_period))
    nb = loop.n_bodies
    n_law = max(len(s.laws) for s in specs)
    kinds = np.zeros((b, n_law), dtype=np.int8)
    params = np.zeros((b, n_law, LAW_PARAM_SIZE))
    state = np.full((b, n_law, LAW_STATE_SIZE), np.nan)
    names = np.full((b, n_law + 1), "", dtype=object)  # column 0: no law
    slot_at = np.full((n_periods + 1, b), -1, dtype=np.int8)  # the slot in charge at each instant
    for i, s in enumerate(specs):
        for j, law in enumerate(s.laws):
            kinds[i, j], params[i, j] = law.kernel()
            names[i, j + 1] = law.name
        # the last activation at or before k is in charge
        for ki, slot in _starts(s, control_period):
            slot_at[ki:, i] = slot
    first = _starts(specs[0], control_period)[0][0]
    # a law is reset when it takes charge: at its slot's first instant (the one-run Supervisor's
    # rule)
    reset_at = np.zeros_like(slot_at)
    reset_at[0] = slot_at[0] >= 0
    reset_at[1:] = (slot_at[1:] != slot_at[:-1]) & (slot_at[1:] >= 0)
    plan_key = (share_key(specs[0], chain, control_period), n_periods)
    plan = _PLANS.get(plan_key)
    record: dict | None = None if plan is not None else {}
    observer = BatchObserver(chain.observer, b, plan=plan, record=record)
    sensors = chain.sensing.sensors
    sensor_parameters = sensors.parameters()
    # the frame schedule; each run's values are kept here
    link = TelemetryLink(chain.sensing.link())
    field = next((f for f in link.telemetry.fields if f.name == "bit_speed"), None)
    # the bit speed's range and quantum, then each run's sampled value
    field_values = np.zeros(3 + b)
    if field is not None:
        field_values[:3] = field.low, field.high, field.quantum()
    sampled: dict[int, np.ndarray] = {}
    diag = np.zeros((n_periods + 1, b, 3))
    held = np.array([float(s.initial_torque) for s in specs])
    out = np.zeros((b, 5))

    def torque(k: int, x: np.ndarray) -> np.ndarray:
        if k < first:
            return held  # hold_torque copies it
        t = wire_time(k * control_period)
        sent = link.sent
        arrived = link.step(t, {"bit_speed": 0.0})
        sample = int(link.sent > sent and field is not None)
        arguments = observer.open(k, [(f, sampled.pop(f.index)) for f in arrived])
        # sensors, the frame's sample, the observer's pass and the laws: one compiled step
        core.sensed_step(b, nb, n_law, t, x, loop.applied, sensors.noise(k), sensor_parameters,
                         field_values, sample, *arguments, kinds, params, state, slot_at[k],
                         reset_at[k], out, held)
        if sample:
            sampled[sent] = field_values[3:].copy()
        observer.close(k, arguments[-2])
        diag[k] = out[:, 1:4]
        return held

    batch = loop.run_sampled(torque, n_periods)
    if record is not None and n_periods in record:
        _PLANS[plan_key] = record
        while len(_PLANS) > PLANS_KEPT:
            _PLANS.pop(next(iter(_PLANS)))
    results = []
    for i in range(b):
        run = batch.run(i)
        n_rows = len(run.time)
        run.active = names[i, slot_at[:n_rows, i].astype(int) + 1]
        run.diagnostics = {k: diag[:n_rows, i, j].copy()
                           for j, k in enumerate(("sliding_surface", "equivalent", "switching"))}
        results.append(_every(run, record_every) if record_every > 1 else run)
    return results, observer.alone.copy()
