"""Robustness-atlas specs: validation and expansion into runs (no ROS, no Dask).

A spec (YAML)::

    name: strings_vs_speed
    base: fig9_smc3              # scenario: timeline, duration, control period, step,
                                 # pre-switch torque
    controllers: [smc1, smc3, soft_torque]   # registry laws (default gains) or
                                 # {name: {law, params}}
                                 # ({..., control_period: 0.001} runs one at its own period; a law
                                 # with a design period, Z-Torque's 1 ms, runs there by default)
    grid:                        # crossed
      preset: [liu, liu_n4]
      weight_on_bit: [20000.0, 40000.0]
      target_speed: [2.0, 4.0]   # every controller's target
      actuator_delay: [0.0, 0.2] # also max_torque, any plant parameter, any controller parameter
      estimate_error: [-0.3, 0.0, 0.3]  # model inputs derived from each cell's string, this
                                 # much off
      sensing: [truth, surface]  # what the law is given (drill_controller.sensing;
                                 # docs/sensing.md): the runs of a cell share one filter
                                 # (drill_controller.sensed_batch)
      telemetry.bit_rate: [3.0, 12.0]  # a setting of the sensing cell's link (Telemetry.of), or
      sensors.speed_noise: [0.005]     # of its surface sensors (SurfaceSensors); CSV column =
                                 # the key
    uncertainty:                 # optional Monte Carlo over the true plant, crossed with the grid
      samples: 100
      seed: 1
      bounds_scale: 1.0          # J_t, k_p, c_p, c_rt uniform within scale x the Table-2
                                 # bounds around the estimates
      relative: {static_friction_coefficient: 0.1}

Each run is a plain dict (picklable, small): the controller under test, its grid cell, its
sample and the true parameters drawn for it. The draws depend on (seed, cell, sample) only,
never on the controller or on how runs are split into tasks, so every controller meets the
same true strings and the atlas is the same whatever the worker count.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from drill_controller.base import ConfigError
from drill_controller.model_inputs import with_model_inputs
from drill_controller.registry import LAWS, law_parameters, make_law, run_period
from drill_controller.smc import Estimates
from drill_plant.parameters import (DrillStringParameters, ParameterError, available_presets,
                                    load_parameters)
from drill_plant.requests import weight_on_bit_error
from drill_plant.yaml_files import read_yaml

from drill_bringup.scenario import Scenario, ScenarioError, load_scenario

PLANT_FIELDS = {f.name
                for f in dataclasses.fields(DrillStringParameters)} - {"n_pipes", "pipe_values"}
DRIVE_KEYS = {"actuator_delay", "max_torque"}
#: Table-2 estimate and bound of each uncertain plant parameter: (plant field, estimate, bound)
UNCERTAIN = {
    "table_inertia": ("table_inertia", "bound_table_inertia"),
    "pipe_stiffness": ("pipe_stiffness", "bound_pipe_stiffness"),
    "pipe_damping": ("pipe_damping", "bound_pipe_damping"),
    "table_viscous_damping": ("table_viscous_damping", "bound_table_viscous_damping"),
}


ATLAS_DIR = Path(__file__).resolve().parent / "atlases"


class AtlasSpecError(ValueError):
    """A spec is invalid; the message names the key."""


@dataclass
class AtlasSpec:
    """A validated atlas spec (see the module docstring)."""

    name: str
    base: Scenario
    controllers: dict[str, dict[str, Any]]
    grid: dict[str, list[Any]]
    samples: int = 0
    seed: int = 1
    bounds_scale: float = 1.0
    relative: dict[str, float] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)
    #: every preset the spec uses, read once by the client: a task carries them (no file access)
    presets: dict[str, DrillStringParameters] = field(default_factory=dict)

    @property
    def grid_keys(self) -> list[str]:
        """The grid's keys, in the spec's order (CSV columns)."""
        return list(self.grid)

    def cells(self) -> list[dict[str, Any]]:
        """Every grid cell (crossed), in a fixed order."""
        keys = self.grid_keys
        return [dict(zip(keys, values))
                for values in itertools.product(*(self.grid[k] for k in keys))]

    def digest(self) -> str:
        """Hash of everything a run's result depends on: the spec as given, the base scenario and
        the presets as read, and the code (a resumed atlas must have the same)."""
        content = {"spec": self.source, "base": dataclasses.asdict(self.base),
                   "presets": {k: dataclasses.asdict(v) for k, v in sorted(self.presets.items())},
                   "code": code_digest()}
        return hashlib.sha256(json.dumps(content, sort_keys=True,
                                         default=repr).encode()).hexdigest()[:16]

    def sampled_parameters(self) -> list[str]:
        """Names of the parameters the Monte Carlo draws (empty without ``uncertainty:``)."""
        if not self.samples:
            return []
        return sorted(set(UNCERTAIN if self.bounds_scale > 0 else []) | set(self.relative))

    @property
    def n_runs(self) -> int:
        """Number of runs: controllers x cells x samples (one run a cell without uncertainty)."""
        return len(self.controllers) * len(self.cells()) * max(self.samples, 1)

    def runs(self) -> list[dict[str, Any]]:
        """Every run: controllers x cells x samples (-1 without uncertainty)."""
        return self.runs_in([(0, self.n_runs)])

    def runs_in(self, ranges: Sequence[tuple[int, int]]) -> list[dict[str, Any]]:
        """The runs with ids in the ranges [start, stop), as :meth:`runs` numbers them
        (controller, then cell, then sample): a chunk's runs, made where they run."""
        cells, names, per = self.cells(), list(self.controllers), max(self.samples, 1)
        periods = {name: self.control_period(name) for name in names}
        out = []
        for start, stop in ranges:
            for run_id in range(start, stop):
                block, s = divmod(run_id, per)
                name, ci = names[block // len(cells)], block % len(cells)
                s = s if self.samples else -1
                out.append({"run_id": run_id, "controller": name,
                            "control_period": periods[name], "cell": ci, **cells[ci],
                            "sample": s, **self.draw(ci, s, cells[ci])})
        return out

    def draw(self, cell_index: int, sample: int, cell: Mapping[str, Any]) -> dict[str, float]:
        """The true parameters of (cell, sample) that differ from the preset (none for sample
        -1)."""
        if sample < 0:
            return {}
        rng = np.random.default_rng([self.seed, cell_index, sample])
        nominal = self.plant_parameters(cell)
        est = Estimates()
        out = {}
        for name in self.sampled_parameters():
            u = float(rng.uniform(-1.0, 1.0))
            if name in self.relative:
                out[name] = float(getattr(nominal, name)) * (1.0 + self.relative[name] * u)
            else:
                estimate, bound = (getattr(est, k) for k in UNCERTAIN[name])
                out[name] = max(estimate + self.bounds_scale * bound * u, 1e-9
                                if name in ("table_inertia", "pipe_stiffness") else 0.0)
        return out

    def plant_parameters(self, cell: Mapping[str, Any], drawn: Mapping[str, float] | None = None
                         ) -> DrillStringParameters:
        """The true string of a run: the base scenario's, the cell's values, the drawn ones."""
        overrides = dict(self.base.plant_overrides)
        overrides.update({k: v for k, v in cell.items() if k in PLANT_FIELDS})
        overrides.update(drawn or {})
        name = cell.get("preset", self.base.preset)
        preset = self.presets[name] if name in self.presets else _preset(name)
        return preset.replace(**overrides) if overrides else preset

    def control_period(self, controller: str) -> float:
        """The control period a controller runs at [s]: its spec's, else its law's design period
        where that is shorter than the base scenario's, else the base scenario's."""
        spec = self.controllers[controller]
        if spec.get("control_period") is not None:
            return float(spec["control_period"])
        return run_period(spec["law"], float(self.base.control_period))

    def law_spec(self, controller: str, cell: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
        """(law, params) of a controller in a cell: grid controller parameters and target applied.

        With an ``estimate_error`` axis the law's model inputs come from the cell's nominal string
        (:func:`drill_controller.model_inputs.model_inputs`); the controller's own params win.
        """
        spec = self.controllers[controller]
        params = dict(spec.get("params") or {})
        if "estimate_error" in cell:
            params = with_model_inputs(spec["law"], params, self.plant_parameters(cell),
                                       cell["estimate_error"])
        known = _parameter_names(spec["law"])
        for key, value in cell.items():
            if key in known and key not in PLANT_FIELDS | DRIVE_KEYS | {"preset"}:
                params[key] = value
        return spec["law"], params


@functools.lru_cache(maxsize=None)
def _parameter_names(law: str) -> frozenset[str]:
    """The parameter names of a law (made once per process: a chunk asks it for every run)."""
    return frozenset(law_parameters(law))


@functools.lru_cache(maxsize=None)
def code_digest() -> str:
    """Hash of the source of the packages an atlas run executes (physics, laws, metrics, atlas)."""
    import drill_controller
    import drill_plant
    h = hashlib.sha256()
    folders = [Path(drill_plant.__file__).parent, Path(drill_controller.__file__).parent]
    files = [f for d in folders for f in sorted(d.rglob("*"))
             if f.suffix in (".py", ".c", ".h", ".yaml")]
    import drill_bringup.scenario as scenario
    files += [Path(__file__).parent / n
              for n in ("atlas.py", "atlas_spec.py")] + [Path(scenario.__file__)]
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def _preset(name: str) -> DrillStringParameters:
    """A preset read once per process (a chunk builds hundreds of strings from it)."""
    return load_parameters(name)


#: most runs in one atlas (controllers x cells x samples; the client streams them, see run_atlas):
#: checked before anything is built or written
MAX_RUNS = 1_000_000
#: most uncertainty samples per cell
MAX_SAMPLES = 10_000
#: largest |target speed| a grid may ask [rad/s] (about 480 rpm: above any rotary drive's range)
MAX_TARGET_SPEED = 50.0


def _number_list(where: str, values: Any, minimum: float | None = None) -> list[float]:
    if not isinstance(values, list) or not values:
        raise AtlasSpecError(f"{where} must be a non-empty list")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or (minimum is not None and v < minimum):
            raise AtlasSpecError(f"{where} values must be finite numbers"
                                 f"{'' if minimum is None else f' >= {minimum:g}'}, got {v!r}")
        out.append(float(v))
    return out


def parse_spec(data: Any, source: str = "spec") -> AtlasSpec:
    """Validate a spec mapping completely; raise AtlasSpecError naming the key."""
    if not isinstance(data, Mapping):
        raise AtlasSpecError(f"{source}: expected a mapping")
    known = {"name", "base", "controllers", "grid", "uncertainty", "description"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise AtlasSpecError(f"{source}: unknown key(s) {unknown}; known: {sorted(known)}")
    data = dict(data)
    base_name = data.get("base", "fig9_smc3")
    if isinstance(base_name, str) and Path(base_name).suffix:
        # workers may run elsewhere: an absolute path
        data["base"] = str(Path(base_name).resolve())
    try:
        base = load_scenario(data.get("base", "fig9_smc3"))
    except ScenarioError as exc:
        raise AtlasSpecError(f"{source}: base: {exc}") from exc
    raw = data.get("controllers")
    controllers: dict[str, dict[str, Any]] = {}
    if isinstance(raw, list) and raw:
        for law in raw:
            if not isinstance(law, str) or law not in LAWS:
                raise AtlasSpecError(
                    f"{source}: controllers: unknown controller {law!r}; known: {sorted(LAWS)}")
            controllers[law] = {"law": law, "params": {}}
    elif isinstance(raw, Mapping) and raw:
        for name, spec in raw.items():
            if not isinstance(spec, Mapping) or "law" not in spec or set(spec) - {"law", "params",
                                                                                "control_period"}:
                raise AtlasSpecError(
                    f"{source}: controllers.{name} takes law, params and control_period")
            if spec.get("params") is not None and not isinstance(spec["params"], Mapping):
                raise AtlasSpecError(f"{source}: controllers.{name}.params must map parameter -> "
                                     f"value, got {type(spec['params']).__name__}")
            controllers[str(name)] = {"law": spec["law"], "params": dict(spec.get("params") or {})}
            if spec.get("control_period") is not None:
                period = _number_list(f"{source}: controllers.{name}.control_period",
                                      [spec["control_period"]], minimum=1e-4)[0]
                controllers[str(name)]["control_period"] = period
    else:
        raise AtlasSpecError(
            f"{source}: controllers must be a non-empty list of laws or mapping of name -> law")
    for name, spec in controllers.items():
        try:
            make_law(spec["law"], spec["params"], name=name)
        except ConfigError as exc:
            raise AtlasSpecError(f"{source}: controllers.{name}: {exc}") from exc
    grid_raw = data.get("grid") or {}
    if not isinstance(grid_raw, Mapping):
        raise AtlasSpecError(f"{source}: grid must be a mapping of key -> list of values")
    law_keys = set().union(*(law_parameters(s["law"]) for s in controllers.values()))
    grid: dict[str, list[Any]] = {}
    for key, values in grid_raw.items():
        where = f"{source}: grid.{key}"
        if key == "preset":
            if not isinstance(values, list) or not values or any(v not in available_presets()
                                                                 for v in values):
                raise AtlasSpecError(
                    f"{where} must list presets of {available_presets()}, got {values!r}")
            grid[key] = list(values)
        elif key == "weight_on_bit":
            grid[key] = _number_list(where, values, 0.0)
            bad = [e for e in map(weight_on_bit_error, grid[key]) if e]
            if bad:
                raise AtlasSpecError(f"{where}: {bad[0]}")
        elif key == "target_speed":
            grid[key] = _number_list(where, values)
            far = [v for v in grid[key] if abs(v) > MAX_TARGET_SPEED]
            if far:
                raise AtlasSpecError(f"{where}: values must be within +-{MAX_TARGET_SPEED:g} "
                                     f"rad/s (+-{MAX_TARGET_SPEED * 30 / math.pi:.0f} rpm), got "
                                     f"{far[0]:g} rad/s")
        elif key == "actuator_delay" or key in PLANT_FIELDS:
            grid[key] = _number_list(where, values, 0.0)
        elif key == "max_torque":
            grid[key] = _number_list(where, values, 0.0)
        elif key == "sensing":
            from drill_controller.sensing import MODES
            if not isinstance(values, list) or not values or any(v not in MODES for v in values):
                raise AtlasSpecError(
                    f"{where} must list sensing modes of {list(MODES)}, got {values!r}")
            grid[key] = list(values)
        elif key.startswith(("telemetry.", "sensors.")):
            grid[key] = _number_list(where, values)
            from drill_controller.sensing import Sensing
            part, setting = key.split(".", 1)
            # each value as the part takes it (a mud-pulse link for telemetry.*)
            for v in grid[key]:
                try:
                    Sensing.from_dict({"mode": "mud_pulse",
                                       part: {setting: int(v)
                                              if setting in ("bit_speed_bits", "overhead_bits",
                                                             "seed") else v}})
                except ValueError as exc:
                    raise AtlasSpecError(f"{where}: {exc}") from None
        elif key == "estimate_error":
            grid[key] = _number_list(where, values, -0.99)
        elif key == "target_speed" or key in law_keys:
            grid[key] = _number_list(where, values)
        else:
            raise AtlasSpecError(f"{where}: unknown key; grid takes preset, weight_on_bit, "
                                 "target_speed, actuator_delay, max_torque, estimate_error, "
                                 "sensing, telemetry.<setting>, sensors.<setting>, a plant "
                                 "parameter or a controller parameter")
    unc = data.get("uncertainty") or {}
    if not isinstance(unc, Mapping) or set(unc) - {"samples", "seed", "bounds_scale", "relative"}:
        raise AtlasSpecError(f"{source}: uncertainty takes samples, seed, bounds_scale, relative")
    samples = unc.get("samples", 0)
    if isinstance(samples, bool) or not isinstance(samples,
                                                   int) or not 0 <= samples <= MAX_SAMPLES:
        raise AtlasSpecError(f"{source}: uncertainty.samples must be an integer in [0, "
                             f"{MAX_SAMPLES}], got {samples!r}")
    runs = len(controllers) * math.prod(len(v) for v in grid.values()) * max(1, samples)
    if runs > MAX_RUNS:
        raise AtlasSpecError(f"{source}: {runs:.3g} runs ({len(controllers)} controllers x "
                             f"{math.prod(len(v) for v in grid.values())} cells x "
                             f"{max(1, samples)} samples); an atlas has at most {MAX_RUNS} (split "
                             "it into several specs)")
    seed = unc.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise AtlasSpecError(f"{source}: uncertainty.seed must be an integer >= 0, got {seed!r}")
    scale = unc.get("bounds_scale", 1.0 if samples else 0.0)
    if isinstance(scale, bool) or not isinstance(scale,
                                                 (int,
                                                  float)) or not math.isfinite(scale) or scale < 0:
        raise AtlasSpecError(
            f"{source}: uncertainty.bounds_scale must be a finite number >= 0, got {scale!r}")
    relative = unc.get("relative") or {}
    if not isinstance(relative, Mapping):
        raise AtlasSpecError(
            f"{source}: uncertainty.relative must map plant parameter -> fraction")
    for k, v in relative.items():
        if k not in PLANT_FIELDS:
            raise AtlasSpecError(f"{source}: uncertainty.relative.{k}: not a plant parameter")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 <= v < 1):
            raise AtlasSpecError(
                f"{source}: uncertainty.relative.{k} must be in [0, 1), got {v!r}")
    try:
        presets = {name: _preset(name) for name in {base.preset, *grid.get("preset", [])}}
    except ParameterError as exc:
        raise AtlasSpecError(f"{source}: {exc}") from exc
    spec = AtlasSpec(str(data.get("name") or Path(source).stem), base, controllers, grid, samples,
                     seed, float(scale), {k: float(v) for k, v in relative.items()}, dict(data),
                     presets)
    # every cell must make a valid plant and valid laws (a bad combination fails here, not in a
    # worker)
    for cell in spec.cells():
        try:
            nominal = spec.plant_parameters(cell)
            spec.plant_parameters(cell,
                                  {k: getattr(nominal, k) for k in spec.sampled_parameters()})
            for name in controllers:
                make_law(*spec.law_spec(name, cell), name=name)
        except (ParameterError, ConfigError) as exc:
            raise AtlasSpecError(f"{source}: grid cell {cell}: {exc}") from exc
    return spec


def load_spec(path: str | Path, samples: int | None = None) -> AtlasSpec:
    """Read and validate a spec file, or a shipped spec by name (``atlases/<name>.yaml``).

    ``samples`` overrides ``uncertainty.samples`` (a larger or smaller study of the same spec).
    """
    data, path = read_yaml(path, "atlas spec", AtlasSpecError, ATLAS_DIR)
    if samples is not None:
        if not (isinstance(data, Mapping) and isinstance(data.get("uncertainty"), Mapping)):
            raise AtlasSpecError(f"{path}: --samples needs an uncertainty: section in the spec "
                                 f"(it says which parameters to draw)")
        data = {**data, "uncertainty": {**data["uncertainty"], "samples": samples}}
    return parse_spec(data, str(path))
