"""Scenarios: a plant, named controllers and a timeline, from YAML; run offline or through ROS.

A scenario file::

    name: fig9_smc3
    description: "..."
    plant: {preset: liu, overrides: {}, step: 0.01}   # step: leave it out for the stable default
    duration: 200.0            # [s]
    control_period: 0.01       # [s]
    controllers:               # name -> law and its parameters
      constant: {law: constant, params: {torque: 3300.0}}
      smc3: {law: smc3}
      # or its model inputs derived from the plant (drill_controller.model_inputs):
      # smc3: {law: smc3, model_inputs: {estimate_error: 0.0}}
    timeline:                  # applied at the first control instant at or after `time`
      - {time: 0.0, activate: constant}
      - {time: 33.0, activate: smc3}
      - {time: 150.0, weight_on_bit: 40000.0}
    sensing: {mode: mud_pulse} # optional: what the laws are given
                               # (drill_controller.sensing.Sensing): truth (default), surface,
                               # mud_pulse, wired_pipe; sensors, telemetry, observer: settings of
                               # each part

The offline run (:func:`run_offline`) and the ROS runner use the same object,
so a figure made either way comes from the same definition.
"""
from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from drill_controller.base import ConfigError, ControlLaw, Measurement
from drill_controller.metrics import run_metrics
from drill_controller.registry import make_law
from drill_controller.sampled import needs_sampling, run_sampled_spec
from drill_controller.sensing import Sensing, SensingChain
from drill_controller.supervisor import Supervisor
from drill_plant.closed_loop import LoopSpec, run_batch
from drill_plant.run_result import RunResult
from drill_plant.names import check_name
from drill_plant.parameters import DrillStringParameters, ParameterError, load_parameters
from drill_plant.requests import MAX_WEIGHT_ON_BIT, event_time_error, weight_on_bit_error
from drill_plant.yaml_files import available, read_yaml

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario file is invalid; the message says where."""


@dataclass(frozen=True)
class TimelineEvent:
    """One timed action: activate a controller or set the weight on bit [N]."""

    time: float
    activate: str | None = None
    weight_on_bit: float | None = None


@dataclass
class Scenario:
    """A run as a scenario file states it: the string, the controllers, the timeline of
    activations and WOB steps, the sensing; times in s, torques in N m, WOB in N."""

    name: str
    description: str
    preset: str
    plant_overrides: dict[str, Any]
    step: float | None
    duration: float
    control_period: float
    controllers: dict[str, dict[str, Any]]
    timeline: list[TimelineEvent]
    source: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    #: parameters of the plant node itself (``plant.node``: e.g. ``lockstep_timeout``), not of the
    #: string
    plant_node: dict[str, Any] = field(default_factory=dict)
    #: what the laws are given (``sensing:``; empty: the true state)
    sensing: dict[str, Any] = field(default_factory=dict)

    def sensing_spec(self) -> Sensing:
        """The scenario's :class:`~drill_controller.sensing.Sensing` (``truth`` when it names
        none)."""
        return Sensing.from_dict(dict(self.sensing))

    def sensing_chain(self) -> SensingChain | None:
        """A fresh sensing chain of one run (None for the truth)."""
        spec = self.sensing_spec()
        return None if spec.mode == "truth" else SensingChain(spec, self.parameters(),
                                                              self.control_period)

    def parameters(self) -> DrillStringParameters:
        """The true string of the scenario: its preset with its overrides."""
        return load_parameters(self.preset, **self.plant_overrides)

    def is_external(self, name: str) -> bool:
        """The controller is a node the user starts (``external: true``), in any language, on any
        host."""
        return bool(self.controllers[name].get("external"))

    def with_controller_under_test(self, node_name: str) -> "Scenario":
        """This scenario with the external node ``node_name`` in place of its controller under
        test.

        The controller activated last (after the constant-torque start) is replaced; its target
        speed is kept for the metrics. Raises ScenarioError for a name a node cannot have or
        one the scenario already uses for another controller.
        """
        reason = check_name("controller under test", node_name)
        if reason:
            raise ScenarioError(reason)
        old = self.controller_under_test
        if node_name != old and node_name in self.controllers:
            raise ScenarioError(f"{node_name!r} already names another controller of {self.name}")
        target = self.target_speed()
        controllers = {(node_name if k == old else k): v for k, v in self.controllers.items()}
        controllers[node_name] = {"external": True,
                                  **({"target_speed": target} if math.isfinite(target) else {})}
        timeline = [dataclasses.replace(e, activate=node_name) if e.activate == old else e
                    for e in self.timeline]
        return dataclasses.replace(self, controllers=controllers, timeline=timeline)

    def controller_parameters(self, name: str) -> dict[str, Any]:
        """The law parameters of a controller: derived model inputs (if asked), then its params."""
        spec = self.controllers[name]
        params = dict(spec.get("params") or {})
        if "model_inputs" in spec:
            from drill_controller.model_inputs import with_model_inputs
            params = with_model_inputs(spec["law"], params, self.parameters(),
                                       self.estimate_error(name))
        return params

    def estimate_error(self, name: str) -> float:
        """The relative error of the model inputs of controller ``name`` (0: exact)."""
        return float((self.controllers[name].get("model_inputs") or {}).get("estimate_error", 0.0))

    def make_controller(self, name: str) -> ControlLaw:
        """The control law of controller ``name`` (ScenarioError for an external one)."""
        if self.is_external(name):
            raise ScenarioError(f"controller {name} is external (a node you start): this scenario "
                                f"runs only through the graph (`scenario {self.name}`)")
        return make_law(self.controllers[name]["law"], self.controller_parameters(name), name=name)

    @property
    def activations(self) -> list[TimelineEvent]:
        """The timeline's activations, in time order."""
        return [e for e in self.timeline if e.activate]

    @property
    def wob_steps(self) -> list[tuple[float, float]]:
        """The timeline's WOB steps: (time [s], weight on bit [N])."""
        return [(e.time, e.weight_on_bit) for e in self.timeline if e.weight_on_bit is not None]

    @property
    def switch_on(self) -> float:
        """Time of the last controller activation (the controller under test)."""
        acts = self.activations
        return acts[-1].time if acts else 0.0

    @property
    def controller_under_test(self) -> str:
        """The controller activated last: the one the run's metrics judge."""
        return self.activations[-1].activate

    def target_speed(self) -> float:
        """The controller under test's target speed [rad/s] (NaN without one)."""
        name = self.controller_under_test
        if self.is_external(name):
            return float(self.controllers[name].get("target_speed", math.nan))
        law = self.make_controller(name)
        return float(getattr(law, "target_speed", math.nan))

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a mapping in the file's form (as stored in a bag's metadata)."""
        return {"name": self.name, "description": self.description,
                "plant": {"preset": self.preset, "overrides": self.plant_overrides,
                          **({"step": self.step} if self.step is not None else {}),
                          **({"node": self.plant_node} if self.plant_node else {})},
                "duration": self.duration, "control_period": self.control_period,
                "controllers": self.controllers,
                "timeline": [{k: v for k, v in vars(e).items() if v is not None}
                             for e in self.timeline],
                             **({"sensing": self.sensing} if self.sensing else {}), **self.extra}


def available_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return available(SCENARIO_DIR)


def _number(where: str, v: Any, minimum: float | None = None, strict: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{where} must be a finite number, got {v!r}")
    if minimum is not None and (v < minimum or (strict and v == minimum)):
        raise ScenarioError(f"{where} must be {'>' if strict else '>='} {minimum}, got {v!r}")
    return float(v)


#: shortest control period a scenario may ask for [s] (10 kHz), and most control steps of a run
MIN_CONTROL_PERIOD = 1e-4
MAX_STEPS = 100_000_000


def _check_timeline(source: Any, timeline: list[TimelineEvent], duration: float,
                    control_period: float) -> None:
    """Refuse what a run could not do as written: events at or after its end, two events of one
    kind at one control instant (the plant and the offline loop would each pick one), an absurd
    rate."""
    from drill_plant.closed_loop import period_index
    if control_period < MIN_CONTROL_PERIOD:
        raise ScenarioError(
            f"{source}: control_period {control_period:g} s is below {MIN_CONTROL_PERIOD:g} s")
    if duration / control_period > MAX_STEPS:
        raise ScenarioError(f"{source}: duration / control_period = "
                            f"{duration / control_period:.3g} steps; at most {MAX_STEPS:g}")
    seen: dict[tuple[str, int], float] = {}
    for ev in timeline:
        what = (f"activate {ev.activate}" if ev.activate
                else f"weight_on_bit {ev.weight_on_bit:g} N")
        if ev.time >= duration:
            raise ScenarioError(f"{source}: timeline event at t = {ev.time:g} s ({what}) is not "
                                f"before the end of the run (duration {duration:g} s): it would "
                                "never happen")
        for kind in (("activate",) if ev.activate else ()) + (("weight_on_bit",)
                                                              if ev.weight_on_bit is not None
                                                               else ()):
            k = period_index(ev.time, control_period)
            if (kind, k) in seen:
                raise ScenarioError(f"{source}: two {kind} events at one control instant (t = "
                                    f"{seen[kind, k]:g} s and {ev.time:g} s, period "
                                    f"{control_period:g} s): which one holds is ambiguous")
            seen[kind, k] = ev.time


def load_scenario(source: str | Path) -> Scenario:
    """Load a shipped scenario by name or a YAML file; validate it completely.

    Raises
    ------
    ScenarioError
        Broken YAML, unknown keys, unknown controllers or laws, bad values.
    """
    data, path = read_yaml(source, "scenario", ScenarioError, SCENARIO_DIR)
    return scenario_from_dict(data, str(path))


def scenario_from_dict(data: Any, source: str = "scenario") -> Scenario:
    """A validated :class:`Scenario` from a scenario file's mapping; ScenarioError says what is
    wrong."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: expected a mapping")
    known = {"name", "description", "plant", "duration", "control_period", "controllers",
             "timeline", "paper", "sensing"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ScenarioError(f"{source}: unknown key(s) {unknown}; known: {sorted(known)}")
    plant = data.get("plant") or {}
    if not isinstance(plant, Mapping) or set(plant) - {"preset", "overrides", "step", "node"}:
        raise ScenarioError(f"{source}: plant takes preset, overrides, step, node")
    plant_node = plant.get("node") or {}
    # names are checked against the node's declared parameters where the node is started (the
    # runner)
    if not isinstance(plant_node, Mapping) or not all(isinstance(k, str) for k in plant_node):
        raise ScenarioError(
            f"{source}: plant.node maps plant node parameter names to values, got {plant_node!r}")
    controllers = data.get("controllers") or {}
    if not isinstance(controllers, Mapping) or not controllers:
        raise ScenarioError(f"{source}: controllers must name at least one controller")
    timeline = []
    for i, ev in enumerate(data.get("timeline") or []):
        where = f"{source}: timeline[{i}]"
        if not isinstance(ev, Mapping) or "time" not in ev or set(ev) - {
            "time", "activate", "weight_on_bit"}:
            raise ScenarioError(
                f"{where}: expected {{time, activate | weight_on_bit}}, got {ev!r}")
        t = _number(f"{where}.time", ev["time"], 0.0)
        if event_time_error("time", t):
            raise ScenarioError(f"{where}: {event_time_error('time', t)}")
        act = ev.get("activate")
        if act is not None and act not in controllers:
            raise ScenarioError(
                f"{where}: activates unknown controller {act!r}; defined: {sorted(controllers)}")
        wob = ev.get("weight_on_bit")
        if wob is not None:
            reason = weight_on_bit_error(wob,
                                         plant_node.get("max_weight_on_bit", MAX_WEIGHT_ON_BIT))
            if reason:
                raise ScenarioError(f"{where}: {reason}")
            wob = float(wob)
        if act is None and wob is None:
            raise ScenarioError(f"{where}: needs activate or weight_on_bit")
        timeline.append(TimelineEvent(t, act, wob))
    timeline.sort(key=lambda e: e.time)
    if not any(e.activate for e in timeline):
        raise ScenarioError(f"{source}: the timeline activates no controller")
    if not isinstance(data.get("sensing") or {}, Mapping):
        raise ScenarioError(f"{source}: sensing must be a mapping (mode, sensors, telemetry, "
                            f"observer), got {data['sensing']!r}")
    control_period = _number(f"{source}: control_period", data.get("control_period", 0.01), 0.0,
                             strict=True)
    step = None
    if "step" in plant:
        step = _number(f"{source}: plant.step", plant["step"], 0.0, strict=True)
        if step > control_period * (1 + 1e-9):
            raise ScenarioError(f"{source}: plant.step ({step:g} s) must not exceed "
                                f"control_period ({control_period:g} s)")
    duration = _number(f"{source}: duration", data.get("duration", 200.0), 0.0, strict=True)
    _check_timeline(source, timeline, duration, control_period)
    sc = Scenario(
        name=str(data.get("name") or Path(source).stem),
        description=str(data.get("description", "")),
        preset=str(plant.get("preset", "liu")),
        plant_overrides=dict(plant.get("overrides") or {}),
        step=step,
        duration=duration,
        control_period=control_period,
        controllers={k: dict(v) for k, v in controllers.items()},
        timeline=timeline, source=source,
        extra={"paper": data["paper"]} if "paper" in data else {},
        plant_node=dict(plant_node),
        sensing=dict(data.get("sensing") or {}),
    )
    try:
        sc.sensing_spec()
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    try:
        from drill_plant.runtime import PlantRuntime
        try:
            PlantRuntime.check_step(sc.parameters(), step, control_period)
        except ValueError as exc:
            if isinstance(exc, ParameterError):
                raise
            raise ScenarioError(f"{source}: plant.step: {exc}") from None
        for name, spec in sc.controllers.items():
            if isinstance(spec, Mapping) and spec.get("external") is not None:
                if spec["external"] is not True or set(spec) - {"external", "target_speed"}:
                    raise ScenarioError(f"{source}: controllers.{name}: an external controller "
                                        "takes external: true and optionally target_speed (for "
                                        "the metrics)")
                if "target_speed" in spec:
                    _number(f"{source}: controllers.{name}.target_speed", spec["target_speed"])
                reason = check_name(f"{source}: controllers.{name}", name)
                if reason:
                    raise ScenarioError(reason)
                continue
            if not isinstance(spec, Mapping) or "law" not in spec or set(spec) - {
                "law", "params", "model_inputs"}:
                raise ScenarioError(f"{source}: controllers.{name} takes law, params and "
                                    "model_inputs (or external: true)")
            if spec.get("params") is not None and not isinstance(spec["params"], Mapping):
                raise ScenarioError(f"{source}: controllers.{name}.params must map parameter -> "
                                    "value (e.g. {torque: 3300.0}), got "
                                    f"{type(spec['params']).__name__} "
                                    f"{str(spec['params'])[:40]!r}")
            mi = spec.get("model_inputs", {})
            if not isinstance(mi, Mapping) or set(mi) - {"estimate_error"}:
                raise ScenarioError(
                    f"{source}: controllers.{name}.model_inputs takes estimate_error")
            sc.make_controller(name)
    except (ParameterError, ConfigError) as exc:
        raise ScenarioError(f"{source}: {exc}") from exc
    return sc


@dataclass
class ScenarioRun:
    """One offline run of a :class:`Scenario`: the scenario and its :class:`RunResult`."""

    scenario: Scenario
    result: RunResult

    @property
    def active(self) -> np.ndarray:
        """Controller name at each sample."""
        return self.result.active

    def metrics(self) -> dict[str, Any]:
        """The run's metrics (:func:`drill_controller.metrics.run_metrics`) for its controller
        under test."""
        sc = self.scenario
        return run_metrics(self.result, sc.target_speed(), sc.switch_on)


def loop_spec(sc: Scenario, params: DrillStringParameters | None = None) -> LoopSpec:
    """The scenario as one run of :mod:`drill_plant.closed_loop` (laws, activations, WOB steps)."""
    names = list(sc.controllers)
    laws = [sc.make_controller(name) for name in names]
    acts = [(e.time, names.index(e.activate)) for e in sc.activations]
    return LoopSpec(params or sc.parameters(), laws, acts, sc.wob_steps)


def run_offline(sc: Scenario) -> ScenarioRun:
    """Run a scenario with the offline engine (the compiled closed loop, a batch of one).

    A law without a compiled kernel (a plugin law), or a scenario whose laws run on a sensing
    chain (``sensing:``), is sampled from Python through the same cycle
    (:func:`drill_controller.sampled.run_sampled_spec`).
    """
    spec = loop_spec(sc)
    chain = sc.sensing_chain()
    if needs_sampling(spec) or chain is not None:
        return ScenarioRun(sc, run_sampled_spec(spec, sc.duration, sc.control_period, sc.step,
                                                sensing=chain))
    result = run_batch([spec], sc.duration, sc.control_period, sc.step).run(0)
    return ScenarioRun(sc, result)


def run_device(sc: Scenario, realism: Any = None) -> tuple[RunResult, dict[str, Any]]:
    """Run a scenario through :class:`drill_plant.runtime.PlantRuntime` without ROS.

    The plant node's cycle (events, measurement with noise, command, delay,
    rate limit, saturation, integration), so the realism options can be
    studied offline. The laws see the measurement; the result holds the true
    states. A run that diverges ends there with ``status == "diverged"``.
    """
    from drill_plant.runtime import PlantRuntime, Realism, Watchdog
    period = sc.control_period
    rt = PlantRuntime(sc.parameters(), period, sc.step, realism or Realism(),
                      Watchdog(command_timeout=3 * period),
                      active_controller=sc.activations[0].activate)
    for ev in sc.timeline:
        if ev.activate and ev is not sc.activations[0]:
            rt.request_switch(ev.activate, ev.time)
        if ev.weight_on_bit is not None:
            rt.request_wob(ev.weight_on_bit, ev.time)
    supervisor = Supervisor({name: sc.make_controller(name) for name in sc.controllers})
    n = int(round(sc.duration / period))
    nb = rt.model.n_bodies
    cols = {k: np.full(n + 1, np.nan)
            for k in ("time", "commanded", "applied", "bit_torque", "wob", "s", "eq", "sw")}
    x_log = np.full((n + 1, rt.model.state_size), np.nan)
    phase = np.zeros(n + 1, dtype=int)
    flags = np.zeros(n + 1, dtype=int)
    active_log = np.empty(n + 1, dtype=object)
    status, message, rows = "completed", "", n + 1
    for k in range(n + 1):
        rt.apply_due_events()
        t = rt.time
        angles, velocities = rt.measurement()
        active = rt.active_controller
        cmd, _ = supervisor.step(active, Measurement(t, angles, velocities, rt.applied_torque))
        rt.submit_command(cmd.torque, active, t)
        cols["time"][k], cols["commanded"][k] = t, cmd.torque
        cols["bit_torque"][k], cols["wob"][k] = rt.bit_torque(), rt.weight_on_bit
        cols["s"][k], cols["eq"][k], cols["sw"][k] = (cmd.sliding_surface, cmd.equivalent,
                                                      cmd.switching)
        x_log[k], phase[k], active_log[k] = rt.state.x[0], rt.phase, active
        try:
            if k < n:
                rt.advance()
            else:
                rt.torque_attempted = rt.torque_in_force()
        except FloatingPointError as exc:
            status, message, rows = "diverged", str(exc), k + 1
            break
        finally:
            cols["applied"][k] = rt.torque_attempted
            flags[k] |= rt.take_faults()
    r = slice(0, rows)
    result = RunResult(
        time=cols["time"][r], angles=x_log[r, :nb], velocities=x_log[r, nb:2 * nb],
        commanded_torque=cols["commanded"][r], applied_torque=cols["applied"][r],
        bit_torque=cols["bit_torque"][r], phase=phase[r], weight_on_bit=cols["wob"][r],
        active=active_log[r],
        diagnostics={"sliding_surface": cols["s"][r], "equivalent": cols["eq"][r],
                     "switching": cols["sw"][r]},
        flags=flags[r], energy=x_log[r, 2 * nb:], status=status, message=message,
        control_period=period,
        params=rt.params, event_overflows=rt.counters["event_overflows"])
    return result, run_metrics(result, sc.target_speed(), sc.switch_on)
