"""Metrics of a run, shared by the offline tables and the bag reports.

Definitions (SI units; ``window`` = 20 s unless stated):

* settling time: the last instant after switch-on at which
  |omega_t - Omega_d| >= 0.05 rad/s (table) or |omega_b - Omega_d| >= 0.01 rad/s
  (bit), measured from switch-on; None if the run ends outside the band or the
  law has no target speed (NaN);
* stick events: entries into the stick phase after switch-on;
* stuck fraction: share of samples after switch-on with the bit stuck;
* SSI: (max omega_b - min omega_b) / (2 mean omega_b) over the last window
  (inf when the mean is 0);
* final |s|: |s| at the last sample that has one, and its max over the last window;
* chattering: total variation of the torque per second and the torque
  peak-to-peak over the last window;
* settled (:func:`settled`): table and bit speed inside their bands over the whole last
  window; UTR (:func:`undershoot_ratio`): (Omega_d - min omega_b) / Omega_d over the last window
  (Aarsnes & van de Wouw 2019).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

PHASE_STICK = 0  # drill_msgs/DrillState.PHASE_STICK
TABLE_BAND = 0.05
BIT_BAND = 0.01


def _last_violation(time: np.ndarray, error: np.ndarray, band: float, t_on: float) -> float | None:
    after = time >= t_on
    bad = np.flatnonzero(after & (np.abs(error) >= band))
    if bad.size == 0:
        return 0.0
    if bad[-1] == len(time) - 1:
        return None
    return float(time[bad[-1] + 1] - t_on)


def settled(time: np.ndarray, table_speed: np.ndarray, bit_speed: np.ndarray,
            target_speed: float, window: float = 20.0) -> bool:
    """Table and bit speed inside their bands (0.05, 0.01 rad/s) over the whole last ``window``
    [s]; False for a law without a target speed (NaN)."""
    if not math.isfinite(target_speed):
        return False
    last = np.asarray(time) >= time[-1] - window
    return (bool(np.all(np.abs(np.asarray(bit_speed)[last] - target_speed) < BIT_BAND))
            and bool(np.all(np.abs(np.asarray(table_speed)[last] - target_speed) < TABLE_BAND)))


def undershoot_ratio(time: np.ndarray, bit_speed: np.ndarray, target_speed: float,
                     window: float = 20.0) -> float:
    """UTR: (target - min bit speed over the last ``window``) / target [-]; NaN without a
    target."""
    if not (math.isfinite(target_speed) and target_speed):
        return math.nan
    last = np.asarray(time) >= time[-1] - window
    return (target_speed - float(np.min(np.asarray(bit_speed)[last]))) / target_speed


def stick_slip_index(bit_speed: np.ndarray) -> float:
    """(max - min) / (2 mean) of the bit speed [-]."""
    mean = float(np.mean(bit_speed))
    spread = float(np.max(bit_speed) - np.min(bit_speed))
    return spread / (2 * mean) if mean > 0 else math.inf


def run_metrics(run: Any, target_speed: float, switch_on: float = 0.0,
                window: float = 20.0) -> dict[str, Any]:
    """:func:`compute_metrics` of a :class:`drill_plant.run_result.RunResult`.

    The torque metrics use the applied torque (what acted on the string), the same
    for offline, device and bag runs; the run's status is reported with them.
    """
    out = compute_metrics(run.time, run.table_speed, run.bit_speed, run.applied_torque, run.phase,
                          target_speed, switch_on, run.diagnostics.get("sliding_surface"),
                          run.control_period, window)
    out["status"] = run.status
    if run.message:
        out["message"] = run.message
    return out


def compute_metrics(time: np.ndarray, table_speed: np.ndarray, bit_speed: np.ndarray,
                    torque: np.ndarray, phase: np.ndarray, target_speed: float,
                    switch_on: float = 0.0, sliding_surface: np.ndarray | None = None,
                    control_period: float | None = None, window: float = 20.0) -> dict[str, Any]:
    """All metrics of one run as a flat dict (see module docstring)."""
    time = np.asarray(time, dtype=float)
    if not math.isfinite(target_speed):
        # a law without a target speed (constant torque) has no band to settle in
        ts = tb = None
    after = time >= switch_on
    last = time >= time[-1] - window
    if math.isfinite(target_speed):
        ts = _last_violation(time, np.asarray(table_speed) - target_speed, TABLE_BAND, switch_on)
        tb = _last_violation(time, np.asarray(bit_speed) - target_speed, BIT_BAND, switch_on)
    stuck = np.asarray(phase) == PHASE_STICK
    entries = stuck[1:] & ~stuck[:-1] & after[1:]
    tq = np.asarray(torque, dtype=float)[last]
    span = float(time[last][-1] - time[last][0]) or 1.0
    out: dict[str, Any] = {
        "target_speed": float(target_speed),
        "switch_on": float(switch_on),
        "control_period": control_period,
        "settling_time_table": ts,
        "settling_time_bit": tb,
        "settling_time": None if ts is None or tb is None else max(ts, tb),
        "stick_events_after_switch_on": int(np.sum(entries)),
        "stuck_fraction_after_switch_on": float(np.mean(stuck[after])) if after.any() else 0.0,
        "ssi_last_window": stick_slip_index(np.asarray(bit_speed)[last]),
        "bit_speed_mean_last_window": float(np.mean(np.asarray(bit_speed)[last])),
        "table_speed_mean_last_window": float(np.mean(np.asarray(table_speed)[last])),
        "torque_total_variation_per_s": float(np.sum(np.abs(np.diff(tq))) / span),
        "torque_peak_to_peak": float(np.ptp(tq)),
        "torque_mean_last_window": float(np.mean(tq)),
    }
    before = time < switch_on
    if before.sum() > 1:
        pre = before & (time >= max(time[0], switch_on - window))
        out["ssi_before_switch_on"] = stick_slip_index(np.asarray(bit_speed)[pre])
    if sliding_surface is not None:
        s = np.abs(np.asarray(sliding_surface, dtype=float))
        finite = np.flatnonzero(np.isfinite(s))  # a bag may lack the answer to its last state
        out["final_abs_s"] = float(s[finite[-1]]) if finite.size else float("nan")
        out["max_abs_s_last_window"] = float(np.nanmax(s[last])) if np.isfinite(
            s[last]).any() else float("nan")
    return out


def batch_window_metrics(time: np.ndarray, table_speed: np.ndarray, bit_speed: np.ndarray,
                         torque: np.ndarray, phase: np.ndarray, target_speed: np.ndarray,
                         switch_on: np.ndarray, window: float = 20.0) -> dict[str, np.ndarray]:
    """The atlas's metrics of B runs on one time base, each an array (B,).

    The same values as :func:`compute_metrics`, :func:`settled` and :func:`undershoot_ratio` give
    run by run (the same operations on the same samples, so equal to the last bit), for runs that
    completed (no NaN row) and have a finite target speed.

    Parameters
    ----------
    time : ndarray (T,)
        Sample times [s], shared by the runs.
    table_speed, bit_speed : ndarray (B, T)
        Rotary-table and bit speed [rad/s] (strided views are fine: nothing is copied whole).
    torque : ndarray (B, T)
        Applied torque [N m].
    phase : ndarray (B, T)
        Bit friction phase (``PHASE_STICK`` = stuck).
    target_speed, switch_on : ndarray (B,)
        Target speed [rad/s] and switch-on time [s] of each run.
    window : float
        The last window [s].

    Returns
    -------
    dict of ndarray
        ``settled`` (bool), ``settling_time`` (float, NaN where :func:`compute_metrics` gives
        None), ``stick_events_after_switch_on`` (int), ``ssi_last_window``, ``utr``,
        ``bit_speed_mean_last_window``, ``torque_peak_to_peak``,
        ``torque_total_variation_per_s``.
    """
    time = np.asarray(time, dtype=float)
    target = np.asarray(target_speed, dtype=float)[:, None]
    on = np.asarray(switch_on, dtype=float)
    last = time >= time[-1] - window
    after = time[None, :] >= on[:, None]

    def settling(speed: np.ndarray, band: float) -> np.ndarray:
        error = np.subtract(speed, target)  # one temporary of (B, T), worked in place
        np.abs(error, out=error)
        bad = np.greater_equal(error, band)
        bad &= after
        rev_first = np.argmax(bad[:, ::-1], axis=1)
        idx = time.size - 1 - rev_first  # last violation
        nxt = np.minimum(idx + 1, time.size - 1)
        out = time[nxt] - on
        out[~bad.any(axis=1)] = 0.0
        out[bad[:, -1]] = np.nan  # ends outside the band
        return out

    ts = settling(table_speed, TABLE_BAND)
    tb = settling(bit_speed, BIT_BAND)
    stuck = np.asarray(phase) == PHASE_STICK
    bit_last = bit_speed[:, last]
    tq = np.asarray(torque, dtype=float)[:, last]
    # sums row by row: a reduction along an axis adds in another order than one over a 1-D array
    mean = np.array([np.mean(row) for row in bit_last])
    spread = np.max(bit_last, axis=1) - np.min(bit_last, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ssi = np.where(mean > 0, spread / (2 * mean), math.inf)
    span = float(time[last][-1] - time[last][0]) or 1.0
    return {
        "settled": (np.all(np.abs(bit_last - target) < BIT_BAND, axis=1)
                    & np.all(np.abs(table_speed[:, last] - target) < TABLE_BAND, axis=1)),
        "settling_time": np.maximum(ts, tb),
        "stick_events_after_switch_on": np.sum(stuck[:, 1:] & ~stuck[:, :-1] & after[:, 1:],
                                               axis=1),
        "ssi_last_window": ssi,
        "utr": (target[:, 0] - np.min(bit_last, axis=1)) / target[:, 0],
        "bit_speed_mean_last_window": mean,
        "torque_peak_to_peak": np.ptp(tq, axis=1),
        "torque_total_variation_per_s": np.array(
            [np.sum(row) for row in np.abs(np.diff(tq, axis=1))]) / span,
    }
