"""Studies on field strings (no ROS): stick-slip period vs top-drive speed, every controller on a
string.

Both run the compiled closed loop (:mod:`drill_plant.closed_loop`) with each law's model inputs
derived from the string (:mod:`drill_controller.model_inputs`); ``strings_doc`` puts them in
docs/strings.md with their figures.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drill_controller.metrics import run_metrics
from drill_controller.model_inputs import string_quantities, with_model_inputs
from drill_controller.registry import make_law, run_period
from drill_plant.closed_loop import LoopSpec, run_batch
from drill_plant.run_result import RunResult
from drill_plant.friction import PHASE_SLIP, PHASE_STICK
from drill_plant.parameters import DrillStringParameters, load_parameters
from drill_plant.string_presets import lumped_of

#: the laws compared on a field string
CONTROLLERS = ("smc1", "smc2", "smc3", "baseline", "stiff_pi", "soft_torque", "z_torque")
#: control period of the studies here; a law with a shorter design period runs at that [s]
CONTROL_PERIOD = 0.01


def string_stiffness(params: DrillStringParameters) -> float:
    """Torsional stiffness of the whole string, top drive to bit, links in series [N m/rad]."""
    chain = lumped_of(params.string, params.element_length)
    return float(1.0 / np.sum(1.0 / chain.link_stiffness))


def stick_slip_period(time: np.ndarray, bit_speed: np.ndarray,
                      phase: np.ndarray) -> tuple[float, float]:
    """(period [s], stuck fraction) of sustained stick-slip in a settled window (nan: none).

    The period is that of the cycle's fundamental in the bit speed's spectrum (0.02-2 Hz): on
    a field string the bit node is light (half an element), so a stick phase holds many brief
    re-sticks; counting stick onsets would measure that chatter, not the cycle.
    """
    stuck = float(np.mean(phase == PHASE_STICK))
    if stuck == 0.0:
        return math.nan, stuck
    dt = float(np.median(np.diff(time)))
    x = bit_speed - np.mean(bit_speed)
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    freq = np.fft.rfftfreq(len(x), dt)
    band = (freq >= 0.02) & (freq <= 2.0)
    f, a = freq[band], spec[band]
    # the fundamental of the cycle: the lowest local peak at least half as strong as the strongest
    peaks = [i for i in range(1, len(a) - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1]
             and a[i] >= 0.5 * a.max()]
    return float(1.0 / f[peaks[0] if peaks else int(np.argmax(a))]), stuck


@dataclass
class PeriodRow:
    """Stick-slip period at one top-drive speed, measured and by Aarsnes & Shor's relation."""

    top_speed: float            # [rad/s]
    measured: float             # period [s] (nan: no sustained stick-slip)
    stuck_fraction: float       # of the settled window
    predicted: float            # (tau_s - tau_k) / (K Omega) + T1 [s]
    build_up: float             # the twist build-up time of the relation [s]
    fundamental: float          # T1 = 1 / f1, top clamped [s]
    table_speed: float          # mean over the last window [rad/s]


def stick_slip_period_rows(preset: str = "vertical_3km", speeds=(1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
                           duration: float = 120.0, settle: float = 40.0) -> list[PeriodRow]:
    """The bit's stick-slip period under a stiff speed PI (the top drive held at ``speeds``).

    Aarsnes & Shor: the period is the twist build-up time (the twist the top must add, divided by
    its speed) plus the fundamental period. The twist added between sticking and breaking loose is
    taken as (tau_s - tau_k) / K: the string carries about the kinetic torque tau_k = mu_c R W when
    the bit stops and must reach the static tau_s = mu_s R W (K the whole string's stiffness).
    """
    p = load_parameters(preset)
    q = string_quantities(p)
    k = string_stiffness(p)
    tau_s = p.static_friction_coefficient * p.bit_radius * p.weight_on_bit
    tau_k = p.coulomb_friction_coefficient * p.bit_radius * p.weight_on_bit
    t1 = 1.0 / q["first_frequency"]
    specs = [LoopSpec(p, [make_law("stiff_pi", with_model_inputs(
        "stiff_pi", {"target_speed": w}, p))], ((0.0, 0),), ()) for w in speeds]
    batch = run_batch(specs, duration, 0.01)
    rows = []
    for i, w in enumerate(speeds):
        run = batch.run(i)
        late = run.time >= settle
        period, stuck = stick_slip_period(run.time[late], run.bit_speed[late], run.phase[late])
        build = (tau_s - tau_k) / (k * w)
        rows.append(PeriodRow(float(w), period, stuck, build + t1, build, t1,
                              float(np.mean(run.table_speed[run.time >= duration - 20.0]))))
    return rows


def controller_runs(preset: str = "well_a", target_speed: float = 8.0, duration: float = 120.0,
                    estimate_error: float = 0.0,
                    laws=CONTROLLERS) -> dict[str, tuple[RunResult, dict]]:
    """Every law of ``laws`` from rest on ``preset`` at ``target_speed`` [rad/s].

    Returns law -> (run, metrics of the last 20 s: stick-slip index, stuck fraction, torque).
    """
    p = load_parameters(preset)
    out = {}
    for law in laws:
        period = run_period(law, CONTROL_PERIOD)
        params = with_model_inputs(law, {"target_speed": target_speed}, p, estimate_error)
        spec = LoopSpec(p, [make_law(law, params)], ((0.0, 0),), ())
        run = run_batch([spec], duration, period,
                        record_every=max(1, int(round(0.01 / period)))).run(0)
        out[law] = (run, run_metrics(run, target_speed))
    return out


def speed_step_arrival(params: DrillStringParameters, top_speed: float = 1.0, limit: float = 3.0,
                       dt: float = 1e-3) -> tuple[float, np.ndarray, np.ndarray]:
    """When a top-drive speed step first reaches the bit (no friction, the string at rest).

    The top body starts at ``top_speed`` [rad/s] with the rest at rest; a free end doubles the
    incident wave, so the front's middle reaches the bit when its speed first equals the top
    speed. Give the top drive a large inertia to hold its speed. Returns (arrival [s], time, bit
    speed).
    """
    from drill_plant.integrator import HybridIntegrator, HybridState
    from drill_plant.model import DrillStringModel
    model = DrillStringModel.from_parameters(params.replace(weight_on_bit=0.0))
    integ = HybridIntegrator(model)
    w0 = np.zeros(model.n_bodies)
    w0[0] = top_speed
    st = HybridState.from_state(model.initial_state(velocities=w0))
    b = 2 * model.n_bodies - 1
    times, bit = [0.0], [0.0]
    arrival = math.nan
    while times[-1] < limit:
        integ.advance_single(st, dt, 0.0, 0.0)
        times.append(times[-1] + dt)
        bit.append(float(st.x[0, b]))
        if math.isnan(arrival) and bit[-1] >= top_speed:
            arrival = times[-1]
    return arrival, np.array(times), np.array(bit)


def energy_residual(preset: str = "well_a", torque: float = 15e3, duration: float = 30.0,
                    compiled: bool = True,
                    element_length: float | None = None) -> tuple[float, dict]:
    """|work in - stored - dissipated| / work in after a constant-torque run, and the terms [J]."""
    from drill_plant.integrator import HybridIntegrator, HybridState
    from drill_plant.model import DrillStringModel
    p = load_parameters(preset, **({"element_length": element_length} if element_length else {}))
    model = DrillStringModel.from_parameters(p)
    integ = HybridIntegrator(model, compiled=compiled)
    st = HybridState.from_state(model.initial_state())
    for _ in range(int(round(duration / 0.1))):
        if compiled:
            integ.advance_single(st, 0.1, torque, p.weight_on_bit)
        else:
            integ.advance(st, 0.1, torque, p.weight_on_bit)
    nb = model.n_bodies
    x = st.x[0]
    w_in, visc, fric = (float(v) for v in x[2 * nb:])
    stored = float(model.kinetic_energy(x[nb:2 * nb]) + model.elastic_energy(x[:nb]))
    return abs(w_in - stored - visc - fric) / w_in, {"work_in": w_in, "stored": stored,
                                                     "viscous": visc,
                                                      "friction": fric}


# -- the peers' published checks (docs/strings.md, "Against the peers") --------------------------
RPM = 2 * math.pi / 60
#: DrillPyze's test case: its Well A off bottom, 60 rpm, 60 s, the bit's swing over the last 20 s
PEER_CASE = "drillpyze_well_a"


def reference_wall_torque(spec, weight_on_bit: float, step: float = 0.5,
                          curvature: bool = True) -> float:
    """Surface torque of a string rotating against its wall friction at kinetic mu [N m],
    independently.

    The vector soft-string form ``|T dt/ds + w z_perp|`` (Johancsik et al. 1984, as DrillPyze
    writes it) on a fine grid from the survey's unit tangents, the tension stepped from the bit up;
    the reference the lumped chain's wall friction (:mod:`drill_plant.torque_drag`) is checked
    against. ``curvature=False`` leaves the tension term out (the weight-only normal force).
    """
    sf = spec.side_friction
    bottoms = np.cumsum([s.length for s in spec.sections])
    torque, tension, depth = 0.0, -float(weight_on_bit), spec.length

    def tangent(a: float) -> np.ndarray:  # x horizontal, z down
        return np.array([math.sin(a), 0.0, math.cos(a)])

    while depth > 1e-9:
        top = max(0.0, depth - step)
        section = spec.sections[int(np.searchsorted(bottoms, 0.5 * (top + depth)))]
        area = math.pi * (section.outer_diameter ** 2 - section.inner_diameter ** 2) / 4
        w = 9.81 * area * (section.density - sf.mud_density) * section.tool_joint_factor
        inc_top, inc_mid, inc_bottom = spec.inclination(np.array([top, 0.5 * (top + depth),
                                                                  depth]))
        kappa = (tangent(inc_bottom) - tangent(inc_top)) / (depth - top)
        t_mid = tangent(inc_mid)
        z_perp = np.array([0.0, 0.0, 1.0]) - t_mid[2] * t_mid
        mid_tension = tension + 0.5 * w * (depth - top) * t_mid[2]
        normal = np.linalg.norm((mid_tension * kappa if curvature else 0.0) + w * z_perp)
        torque += sf.kinetic_coefficient * normal * (depth - top) * section.outer_diameter / 2
        tension += w * (depth - top) * t_mid[2]
        depth = top
    return torque


@dataclass
class OffBottomRun:
    """One off-bottom start-up on the peers' case: the bit's speed over the last 20 s [rpm]."""

    label: str
    swing: float
    lowest: float
    mean: float
    period: float               # of the bit speed's fundamental over the last half (nan: no stick)
    run: RunResult


def off_bottom_runs(cases, preset: str = PEER_CASE, period: float = 0.001,
                    duration: float = 60.0, target_rpm: float = 60.0) -> list[OffBottomRun]:
    """DrillPyze's off-bottom test on ``preset``: each (label, law, params) from rest at
    ``target_rpm``.

    Laws get the string's model inputs; ``stiff_pi`` gets DrillPyze's stiff gains (Kp = 100 Z,
    Ki = 5 J_TD) unless ``params`` says otherwise.
    """
    p = load_parameters(preset)
    q = string_quantities(p)
    specs = []
    for _label, law, params in cases:
        gains = {"proportional_gain": 100 * q["impedance"],
                 "integral_gain": 5 * q["table_inertia"]} \
            if law == "stiff_pi" else {}
        specs.append(LoopSpec(p, [make_law(law, with_model_inputs(
            law, {"target_speed": target_rpm * RPM, **gains, **params}, p))]))
    batch = run_batch(specs, duration, period, record_every=max(1, round(0.01 / period)))
    out = []
    for i, (label, _law, _params) in enumerate(cases):
        run = batch.run(i)
        late = run.time > duration - 20.0
        rpm = run.bit_speed[late] / RPM
        half = run.time > duration / 2  # the period over the last half: finer in frequency
        per, _ = stick_slip_period(run.time[half], run.bit_speed[half],
                                   np.where(run.bit_speed[half] < 0.1, PHASE_STICK, PHASE_SLIP))
        out.append(OffBottomRun(label, float(rpm.max() - rpm.min()), float(rpm.min()),
                                float(rpm.mean()), per, run))
    return out


def steady_rotation_torque(preset: str = PEER_CASE, target_rpm: float = 80.0,
                           duration: float = 90.0) -> tuple[float, float]:
    """(drive torque less the fluid drag, wall torque of torque and drag) [N m] rotating steadily.

    SoftTorque at f1 turns the string off bottom at ``target_rpm`` without stick-slip; over the
    last 10 s the drive torque minus the fluid damping's torque is the wall friction's, which
    soft-string torque and drag gives from the survey (:func:`reference_wall_torque`).
    """
    p = load_parameters(preset)
    law = make_law("soft_torque",
                   with_model_inputs("soft_torque", {"target_speed": target_rpm * RPM}, p))
    run = run_batch([LoopSpec(p, [law])], duration, 0.01).run(0)
    chain = lumped_of(p.string, p.element_length)
    late = run.time > duration - 10.0
    drag = run.velocities[late] @ chain.fluid_damping
    spec = chain.spec
    return float(np.mean(run.applied_torque[late] - drag)), reference_wall_torque(spec,
                                                                                  spec.bit_rock.weight_on_bit)
