"""Torsional modes of a string: ``ros2 run drill_plant modes SPEC [--top fixed|free] [--count K]
[--plot FILE]``.

``SPEC`` is a shipped string (``vertical_3km``, ``well_a``) or a YAML file
(:mod:`drill_plant.strings`). Prints JSON: ``frequencies_hz`` (ascending; with a
free top the rigid-body mode is left out), ``wave_speed_m_s`` (length over the
wave's travel time top to bit), ``travel_time_s``, ``length_m``, ``elements``, and
per section its wave speed and impedance. ``--plot`` draws the mode shapes.
"""
from __future__ import annotations

import argparse
import json
import sys

from .strings import StringSpecError, load_string, lump
from .torsional_modes import natural_frequencies
from .tool_main import interruptible, tool_description


def describe(spec, top: str = "fixed", count: int = 6) -> dict:
    """The JSON ``modes`` prints."""
    chain = lump(spec)
    freqs = natural_frequencies(chain, top, count)
    travel = sum(s.length / s.wave_speed for s in spec.sections)
    return {"name": spec.name, "top": top, "length_m": spec.length, "elements": chain.elements,
            "element_length_m": spec.element_length, "frequencies_hz": [float(f) for f in freqs],
            "wave_speed_m_s": spec.length / travel, "travel_time_s": travel,
            "sections": [{"kind": s.kind, "length_m": s.length, "wave_speed_m_s": s.wave_speed,
                          "impedance_n_m_s": s.impedance} for s in spec.sections]}


def plot_shapes(spec, top: str, count: int, path: str) -> None:
    """Plot the first ``count`` mode shapes of ``spec`` (``top`` fixed or free) to ``path``."""
    from .plotting import plt, save
    chain = lump(spec)
    freqs, shapes = natural_frequencies(chain, top, count, vectors=True)
    fig, ax = plt.subplots(figsize=(5, 6))
    for i, f in enumerate(freqs):
        ax.plot(shapes[:, i], chain.node_depth, label=f"mode {i + 1}: {f:.3f} Hz")
    ax.invert_yaxis()
    ax.set_xlabel("angle (largest = 1)")
    ax.set_ylabel("measured depth [m]")
    ax.set_title(f"{spec.name}: {top} top, {chain.elements} elements", fontsize=10)
    ax.legend(fontsize=8)
    save(fig, path)


@interruptible("modes")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_plant modes SPEC``: the string's modes as JSON (module docstring)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("spec", help="shipped string name or YAML file")
    ap.add_argument("--top", choices=["fixed", "free"], default="fixed",
                    help="fixed: a stiff speed-controlled drive; "
                         "free: the top-drive inertia moves")
    ap.add_argument("--count", type=int, default=6, help="number of modes")
    ap.add_argument("--element-length", type=float, default=None,
                    help="override the spec's element length [m]")
    ap.add_argument("--plot", default=None, metavar="FILE", help="PNG of the mode shapes")
    args = ap.parse_args(argv)
    if args.count < 1:
        print(f"modes: --count must be >= 1, got {args.count}", file=sys.stderr)
        return 2
    try:
        spec = load_string(args.spec)
        if args.element_length is not None:
            spec = spec.with_element_length(args.element_length)
    except StringSpecError as exc:
        print(f"modes: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(describe(spec, args.top, args.count), indent=1))
    if args.plot:
        plot_shapes(spec, args.top, min(args.count, 4), args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
