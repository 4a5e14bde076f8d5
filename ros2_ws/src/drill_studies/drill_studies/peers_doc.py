"""docs/strings.md, "Against the peers": the peers' published checks run on our strings.

DrillPyze's verification set (wave arrival, fundamental period, torque and drag, energy, its
Z-Torque test on Well A) and Aarsnes & Shor's off-bottom behaviour, each number computed here
(``ros2 run drill_studies strings_doc`` writes the section; ``test_peers.py`` asserts the same
tolerances).
"""
from __future__ import annotations

from pathlib import Path

from drill_controller.metrics import stick_slip_index
from drill_plant.strings import load_string, lump

from . import field_strings as fs

#: the section's prose; its numbers are format fields
TEMPLATE = (Path(__file__).resolve().parent / "templates" / "strings_peers.md").read_text()
#: the off-bottom runs of the section: (label, law, params, control period [s])
OFF_BOTTOM = (("stiff PI (Kp = 100 Z, Ki = 5 J_TD)", "stiff_pi", {}, 0.001),
              ("Z-Torque, torque sub, t_hp = 2 s", "z_torque", {"pipe_torque": "torque_sub",
                                                                "torque_highpass": 2.0}, 0.001),
              ("Z-Torque, drive estimate, t_hp = 2 s", "z_torque", {"torque_highpass": 2.0},
               0.001),
              ("Z-Torque, drive estimate, t_hp = 10 s (its default)", "z_torque", {}, 0.001),
              ("Z-Torque, NORCE tuning (wave gain 0.25, 20 s, 5 ms, 2 ms)", "z_torque",
               {"wave_gain": 0.25, "torque_highpass": 20.0, "torque_lowpass": 0.005,
                "encoder_filter": 0.002}, 0.001),
              ("Z-Torque, drive estimate, t_hp = 2 s, at 10 ms", "z_torque",
               {"torque_highpass": 2.0}, 0.01), ("SoftTorque at f1", "soft_torque", {}, 0.01))


def _off_bottom() -> list[fs.OffBottomRun]:
    out = []
    for period in sorted({c[3] for c in OFF_BOTTOM}):
        cases = [(label, law, params) for label, law, params, per in OFF_BOTTOM if per == period]
        out += fs.off_bottom_runs(cases, period=period)
    order = [c[0] for c in OFF_BOTTOM]
    return sorted(out, key=lambda r: order.index(r.label))


def peers_section(figdir: Path, plt, save, f1_error: float, arrival_error: float) -> list[str]:
    """The section's lines; its figure goes to ``figdir``.

    ``f1_error``: relative error of f1 of a uniform 2,000 m string at 5 m elements (fixed top, free
    bit) against c / 4L; ``arrival_error``: of a speed step's arrival at the bit against L / c
    (both computed by strings_doc's wave-theory checks).
    """
    measured, reference = fs.steady_rotation_torque()
    peer = load_string(fs.PEER_CASE)
    lumped_wall = float(lump(peer).side_kinetic.sum())
    weight_only = fs.reference_wall_torque(peer, 0.0, curvature=False)
    energy, _terms = fs.energy_residual(fs.PEER_CASE, torque=8e3, duration=30.0)
    runs = _off_bottom()
    by = {r.label: r for r in runs}
    stiff, sub, est = (by[OFF_BOTTOM[i][0]] for i in range(3))
    long_stiff, = fs.off_bottom_runs([("stiff", "stiff_pi", {})], duration=200.0)
    late = long_stiff.run.time > 180.0
    ssi = stick_slip_index(long_stiff.run.bit_speed[late])
    period_of = {c[0]: c[3] for c in OFF_BOTTOM}
    rows = [f"| {r.label} | {period_of[r.label] * 1e3:g} | {r.swing:.1f} | {r.lowest:.1f} | "
            f"{r.mean:.1f} |" for r in runs]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for r in runs[:3] + runs[-1:]:
        ax.plot(r.run.time, r.run.bit_speed / fs.RPM, linewidth=0.8, label=r.label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bit speed [rpm]")
    ax.set_title(f"{fs.PEER_CASE}: off bottom, 60 rpm set point")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    save(fig, figdir / "peers_off_bottom.png")
    text = TEMPLATE.format(
        case=fs.PEER_CASE, f1_error=f1_error, arrival_error=arrival_error, measured=measured,
        reference=reference, measured_error=measured / reference - 1, lumped_wall=lumped_wall,
        lumped_error=lumped_wall / reference - 1, weight_only=weight_only,
        weight_only_error=weight_only / reference - 1, energy=energy, stiff=stiff, sub=sub,
        est=est, ssi=ssi, long_period=long_stiff.period, run_rows="\n".join(rows),
        default=by[OFF_BOTTOM[3][0]], slow=by[OFF_BOTTOM[5][0]])
    return text.split("\n")
