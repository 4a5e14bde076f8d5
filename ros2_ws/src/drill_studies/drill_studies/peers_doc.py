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
    L = ["## Against the peers", "",
         "The checks DrillPyze publishes for its model (`tests/test_dynamics.py`: wave arrival, "
         "fundamental period, torque and drag, energy, its Z-Torque test) and Aarsnes & Shor's "
         f"off-bottom behaviour, run here. The peers' case is `{fs.PEER_CASE}` "
         f"(`drill_plant/strings/{fs.PEER_CASE}.yaml`): DrillPyze's Well A geometry and survey "
         "with steel at G = 79.3 GPa, its top-drive inertia (2,000 kg m^2) and torsional damping "
         "rate (k_t = 0.1 1/s as `damping: {rate: 0.1}`), the open-hole wall friction 0.45 / "
         "0.25 with the static-to-kinetic transition at 1 rad/s, off bottom.", "",
         "| check | the peers | here |", "|---|---|---|",
         "| fundamental f1 of a uniform 2,000 m string, fixed top, free bit, 5 m elements | "
         f"within 0.2 % of c / 4L | {f1_error:+.2e} |",
         "| torsional wave arrival at the bit of a uniform 3,000 m string | within 1 % of L / c "
         f"| {arrival_error:+.2%} |",
         "| steady rotation off bottom at 80 rpm: drive torque less fluid drag vs soft-string "
         f"torque and drag (vector form, 0.5 m steps) | within 2 % | {measured:.0f} vs "
         f"{reference:.0f} N m ({measured / reference - 1:+.1%}) |",
         "| wall torque of the lumped chain (sum of its kinetic side friction) vs the same "
         f"torque and drag | within 2 % | {lumped_wall:.0f} vs {reference:.0f} N m "
         f"({lumped_wall / reference - 1:+.1%}); without the tension x curvature term "
         f"{weight_only:.0f} N m ({weight_only / reference - 1:+.1%}) |",
         "| energy balance, 8 kN m for 30 s (fluid damping and wall friction) | within 3 % | "
         f"residual {energy:.1e} of the work in |",
         "| Well A off bottom, 60 rpm, 60 s: bit swing over the last 20 s, stiff drive | > 100 "
         f"rpm (185 measured) | {stiff.swing:.0f} rpm (lowest {stiff.lowest:.1f} rpm: it sticks) "
         "|",
         f"| the same, Z-Torque (t_hp = 2 s, as the test) | < 5 rpm | torque sub {sub.swing:.1f} "
         f"rpm, drive estimate {est.swing:.1f} rpm |",
         "| off bottom under a stiff drive (Aarsnes & Shor; DrillPyze's Well A) | stick-slip "
         f"from wall friction alone, index ~1.5, period ~4.5-4.9 s | index {ssi:.2f}, period "
         f"{long_stiff.period:.2f} s (200 s run, last 100 s) |", "",
         "Every off-bottom run of the case (from rest, target 60 rpm; swing, lowest and mean bit "
         "speed over the last 20 s of 60 s):", "",
         "| controller | control period [ms] | swing [rpm] | lowest [rpm] | mean [rpm] |",
         "|---|---|---|---|---|"]
    period_of = {c[0]: c[3] for c in OFF_BOTTOM}
    for r in runs:
        L.append(f"| {r.label} | {period_of[r.label] * 1e3:g} | {r.swing:.1f} | {r.lowest:.1f} | "
                 f"{r.mean:.1f} |")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for r in runs[:3] + runs[-1:]:
        ax.plot(r.run.time, r.run.bit_speed / fs.RPM, linewidth=0.8, label=r.label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bit speed [rpm]")
    ax.set_title(f"{fs.PEER_CASE}: off bottom, 60 rpm set point")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    save(fig, figdir / "peers_off_bottom.png")
    default = by[OFF_BOTTOM[3][0]]
    slow = by[OFF_BOTTOM[5][0]]
    L += ["", "What the runs show:", "",
          "- **Wall friction alone sticks the string off bottom** under a stiff drive: the bit "
          "stops in every cycle with no bit-rock contact, because the wall's static friction "
          "exceeds its kinetic one (0.45 / 0.25) and the transition (1 rad/s) lets a slowing "
          "string lock before it turns again.",
          "- **Z-Torque removes it**, in both of its forms, by making the top drive a matched "
          "impedance to the torsional wave: the band-passed top-pipe torque over Z lowers the "
          "speed reference when a wave arrives, so the top absorbs it instead of reflecting it. "
          "The drive estimate does as well as the torque sub because it is built so that the "
          "drive's own command cancels out of it (drive torque and J_TD times acceleration over "
          "the same period, through the same filter).",
          "- **Its high-pass sets how fast it reaches the set point**: with its default 10 s "
          "high-pass the slow rise of the pipe torque while the string breaks free also lowers "
          "the reference, so the string is still converging after 60 s (swing "
          f"{default.swing:.1f} rpm, mean {default.mean:.1f} rpm); the published test uses 2 s.",
          "- **It needs its fast loop**: its 1 ms filters are not resolved at a 10 ms control "
          f"period (swing {slow.swing:.1f} rpm), hence its 1 ms design period in the atlas "
          "(`DESIGN_PERIOD`).",
          "- **SoftTorque** tuned to f1 keeps the bit turning (it never stops) but leaves a slow "
          "oscillation at this inertia.", "",
          "![off bottom on the peers' case](figures/strings/peers_off_bottom.png)", ""]
    return L
