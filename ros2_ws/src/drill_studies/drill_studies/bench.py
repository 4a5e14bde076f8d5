"""One benchmark command: ``ros2 run drill_studies bench [--smoke] [--out docs]`` (``make bench``).

Measures every stage, each next to a baseline measured in the same run, and
writes ``benchmarks.md`` and ``benchmarks.json``. ``--smoke`` runs tiny
versions of every stage (seconds; used by the test suite so this cannot rot).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from drill_controller.base import Measurement, torque_source
from drill_controller.registry import make_law
from drill_plant.closed_loop import LoopSpec, run_batch
from drill_plant.integrator import HybridIntegrator, HybridState
from drill_plant.model import DrillStringModel
from drill_plant.parameters import load_parameters
from drill_plant.progress import Progress
from drill_plant.reference import closed_loop_reference
from drill_plant.simulate import simulate, simulate_batch

from drill_bringup import processes
from drill_tools.provenance import machine
from drill_plant.tool_main import interruptible


def spread(samples: list[float]) -> dict:
    a = np.asarray(samples, dtype=float)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()), "n": len(a)}


def timed(fn, reps: int, warmup: int = 1) -> list[float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


# -- offline engine -------------------------------------------------------------
def _python_sampled(law):
    """The law sampled from Python every period: the single-run path before the compiled loop."""
    inner = torque_source(law)
    return lambda t, angles, velocities: inner(t, angles, velocities)


def _numpy_run(p, law, duration: float, period: float) -> None:
    """The numpy integrator (compiled=False) under the law, a Python loop: the reference path."""
    model = DrillStringModel.from_parameters(p)
    integ = HybridIntegrator(model, min(0.01, period), compiled=False)
    state = HybridState.from_state(model.initial_state())
    nb = model.n_bodies
    for k in range(int(round(duration / period))):
        x = state.x[0]
        u = law.update(Measurement(k * period, x[:nb].copy(), x[nb:2 * nb].copy())).torque
        integ.advance(state, period, u, p.weight_on_bit)


def _uncertain_specs(p, b: int, seed: int = 1) -> list:
    """B SMC-III runs on strings drawn within the paper's bounds (Table 2), WOB and target varied."""
    rng = np.random.default_rng(seed)
    specs = []
    for _ in range(b):
        true = p.replace(table_inertia=float(rng.uniform(650.0, 950.0)),
                         pipe_stiffness=float(rng.uniform(600.0, 800.0)),
                         weight_on_bit=float(rng.uniform(20e3, 50e3)))
        law = make_law("smc3", {"target_speed": float(rng.uniform(2.0, 5.0))})
        specs.append(LoopSpec(true, [make_law("constant", {"torque": 3300.0}), law], [(0.0, 0), (33.0, 1)]))
    return specs


def bench_offline(smoke: bool) -> dict:
    """Liu n = 1: one SMC-III run at 1 kHz and 100 Hz, and a batch, each against baselines of the same run.

    Baselines: the law sampled from Python each period through the same cycle (the
    single-run path as it was), the numpy integrator in a Python loop, and scipy's
    solve_ivp with events (drill_plant.reference).
    """
    p = load_parameters("liu")
    duration = 2.0 if smoke else 200.0
    reps = 1 if smoke else 3
    res: dict = {}
    for period in (0.001, 0.01):
        hz = f"{1 / period:.0f} Hz"
        ours = timed(lambda: simulate(p, torque_source(make_law("smc3")), duration, period), reps)
        python = timed(lambda: simulate(p, _python_sampled(make_law("smc3")), duration, period), 1, 0)[0]
        numpy_wall = timed(lambda: _numpy_run(p, make_law("smc3"), duration, period), 1, 0)[0]
        scipy_dur = duration if period == 0.01 else duration / 10
        t0 = time.perf_counter()
        closed_loop_reference(p, torque_source(make_law("smc3")), scipy_dur, period)
        scipy_wall = (time.perf_counter() - t0) * duration / scipy_dur
        med = float(np.median(ours))
        res[f"{hz} smc3"] = {"duration_s": duration, "ours_s": spread(ours), "python_sampled_s": python,
                             "numpy_path_s": numpy_wall, "scipy_solve_ivp_s": scipy_wall,
                             "scipy_measured_over_s": scipy_dur,
                             "speedup_vs_python_sampled": python / med, "speedup_vs_numpy": numpy_wall / med,
                             "speedup_vs_scipy": scipy_wall / med}
    b = 20 if smoke else 1000
    dur = 10.0 if smoke else 200.0
    specs = _uncertain_specs(p, b)
    t0 = time.perf_counter()
    batch = run_batch(specs, dur, 0.01, 0.01, record_every=10)
    wall = time.perf_counter() - t0
    single = res["100 Hz smc3"]
    single_rate = single["duration_s"] / single["python_sampled_s"]
    rate = b * dur / wall
    res["batch"] = {"batch": b, "duration_s": dur, "control_period_s": 0.01, "step_s": 0.01, "wall_s": wall,
                    "sim_s_per_wall_s": rate, "completed": int(np.sum(batch.status == 0)),
                    "single_python_sampled_sim_s_per_wall_s": single_rate,
                    "scipy_sim_s_per_wall_s": single["duration_s"] / single["scipy_solve_ivp_s"],
                    "ratio_vs_single_path": rate / single_rate,
                    "ratio_vs_scipy": rate / (single["duration_s"] / single["scipy_solve_ivp_s"])}
    bo = 8 if smoke else 256
    dur_o = 5.0 if smoke else 60.0
    torques = np.linspace(2500.0, 9000.0, bo)
    wall_o = timed(lambda: simulate_batch(p, torques, dur_o, record_period=0.05), 1, 0)[0]
    res["open_loop_batch"] = {"batch": bo, "duration_s": dur_o, "sim_s_per_wall_s": bo * dur_o / wall_o}
    return res


def bench_atlas(smoke: bool, out: Path) -> dict:
    """An SMC-III atlas of 10,000 Monte Carlo runs (Liu, 200 s, 10 ms) on a 2-worker LocalCluster, start-up included.

    Baselines in the same run: the same runs one at a time through the compiled single-run path
    (a batch of one each) and through the Python-sampled path, each timed on a subset and scaled.
    """
    from .atlas import loop_spec_of, run_atlas
    from .atlas_spec import parse_spec
    n = 200 if smoke else 10000
    spec = parse_spec({"name": "bench_atlas", "base": "fig9_smc3", "controllers": ["smc3"],
                       "uncertainty": {"samples": n, "seed": 5, "bounds_scale": 1.0}})
    t0 = time.perf_counter()
    summary = run_atlas(spec, out / "bench_atlas", workers=2, progress=False)
    wall = time.perf_counter() - t0
    runs = spec.runs()
    subset = runs[:10 if smoke else 40]
    base = spec.base
    t0 = time.perf_counter()
    for r in subset:
        run_batch([loop_spec_of(spec, r)[0]], base.duration, base.control_period, base.step)
    single = (time.perf_counter() - t0) / len(subset)
    few = subset[:3]
    t0 = time.perf_counter()
    for r in few:
        ls = loop_spec_of(spec, r)[0]
        law = ls.laws[1]
        simulate(ls.params, _python_sampled(law), base.duration, base.control_period)
    python_single = (time.perf_counter() - t0) / len(few)
    return {"runs": n, "workers": 2, "wall_s": wall, "runs_per_s": n / wall,
            "settled": summary["controllers"]["smc3"]["settled"],
            "single_compiled_s_per_run": single, "single_python_sampled_s_per_run": python_single,
            "ratio_vs_single_compiled": single * n / wall, "ratio_vs_single_python_sampled": python_single * n / wall}


def bench_fig4(smoke: bool, out: Path) -> dict:
    exe = processes.find_executable("drill_plant", "bifurcation")
    args = ["--out", str(out / "fig4_bench.png")]
    if smoke:
        args += ["--wob", "30000", "--duration", "4", "--discard", "2", "--resolution", "500"]
    t0 = time.perf_counter()
    subprocess.run([str(exe), *args], check=True, capture_output=True, env=processes.node_env())
    return {"wall_s": time.perf_counter() - t0, "default": not smoke}


# -- ROS graph --------------------------------------------------------------------
class _Listener:
    """Receive times of states and commands, on a background thread."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from drill_msgs.msg import DrillState, TorqueCommand
        from drill_plant.qos import WATCH_QOS
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("bench_listener", context=self.ctx)
        self.states: dict[int, float] = {}
        self.sent: dict[int, int] = {}  # the plant's own write time of each state (DDS source timestamp) [ns]
        self.cmds: dict[int, float] = {}

        def on_state(m, info):
            self.states.setdefault(m.sequence, time.perf_counter())
            self.sent.setdefault(m.sequence, int(info["source_timestamp"]))
        self.node.create_subscription(DrillState, "/drill/state", on_state, WATCH_QOS)
        self.node.create_subscription(TorqueCommand, "/drill/torque_cmd",
                                      lambda m: self.cmds.setdefault(m.state_sequence, time.perf_counter()), WATCH_QOS)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.stop = False
        self.th = threading.Thread(target=self._spin, daemon=True)
        self.th.start()

    def _spin(self):
        while not self.stop:
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.stop = True
        self.th.join(2)
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def _cpu(pid: int) -> float:
    import psutil
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


class ViewHeardNoStates(RuntimeError):
    """The live view sent on (almost) none of a run's states while it sent on its commands."""


def _lockstep_rate(log_dir: Path, steps: int, tag: str = "", live: str = "") -> float:
    """Steps per second of a lockstep plant + constant controller (the plant times its own steps).

    ``live``: also run the live view, with no client (``"idle"``) or one client subscribed to
    every channel (``"client"``).
    """
    import re

    from drill_tools.foxglove_client import FoxgloveClient, wait_for_live_url
    from drill_tools.listener import Listener
    pr = processes.Group(log_dir)
    client = None
    try:
        pr.start(f"constant{tag}", "drill_controller", "constant")
        if live:
            proc = pr.start(f"live{tag}", "drill_tools", "live", "--port", "0")
            url = wait_for_live_url(lambda: pr.log(f"live{tag}"), proc)
            if live == "client":
                client = FoxgloveClient(url)
                client.wait_for(lambda: len(client.channels) >= 8, 30, "the advertised channels")
                client.subscribe(sorted(client.topics()))
                # the view reads the states once it has handled the subscription: only then the plant
                pr.wait_log(f"live{tag}", "reading /drill/state", 30)
        # the plant waits for its controller, not for a spectator: a 0.5 s run once ended, with one core
        # busy, before the view had matched the new plant's state writer (it sent on commands and no
        # state). With a client the run starts once the view says it reads the plant's states.
        waiting = ["-p", "wait_for_start:=true"] if client is not None else []
        plant = pr.start(f"plant{tag}", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep",
                         "-p", f"duration:={steps * 0.01}", "-p", "initial_torque:=3300.0", *waiting)
        if client is not None:
            pr.wait_log(f"live{tag}", "/drill/state: 1 publisher(s) matched", 60)
            starter = Listener({}, name="bench_starter")
            try:
                if not starter.start_plant():
                    raise RuntimeError("the plant refused /drill/start")
            finally:
                starter.close()
        plant.wait(240)
        if client is not None:
            # what a viewer sees of the run: the states the view sent on, as they arrive
            try:
                client.wait_for(lambda: len(client.messages["/drill/state"]) >= min(steps // 10, 100), 30,
                                "the live client's states")
            except TimeoutError:
                raise ViewHeardNoStates(
                    f"the view sent on {len(client.messages['/drill/state'])} states and "
                    f"{len(client.messages['/drill/torque_cmd'])} commands of {steps + 1}") from None
    finally:
        if client is not None:
            client.close()
        pr.close()
    found = re.search(r"\(([\d.]+) steps/s\)", (log_dir / f"plant{tag}.log").read_text())
    return float(found.group(1))


def bench_lockstep(smoke: bool, log_dir: Path) -> dict:
    """Lockstep plant + constant controller, nothing else listening, vs a bare ping-pong."""
    steps = 300 if smoke else 3000
    rate = _lockstep_rate(log_dir, steps)
    pong = processes.start_module("drill_studies.pingpong", ["pong"])
    try:
        out = subprocess.run([sys.executable, "-m", "drill_studies.pingpong", "ping", str(steps)],
                             capture_output=True, text=True, env=processes.node_env(), timeout=120)
        ping = float(out.stdout.strip().splitlines()[-1])
    finally:
        processes.stop(pong)
    return {"steps": steps, "lockstep_steps_per_s": rate, "pingpong_round_trips_per_s": ping,
            "ratio": rate / ping}


def bench_live(smoke: bool, log_dir: Path) -> dict:
    """The lockstep loop without ``live``, with it and no client, with one client; interleaved repetitions."""
    steps, reps = (300, 1) if smoke else (3000, 5)
    rates: dict[str, list[float]] = {"without": [], "idle": [], "client": []}
    for rep in range(reps):
        for mode in rates:
            rates[mode].append(_lockstep_rate(log_dir, steps, f"_{mode}{rep}", "" if mode == "without" else mode))
    med = {k: float(np.median(v)) for k, v in rates.items()}
    return {"steps": steps, "reps": reps, "steps_per_s": {k: spread(v) for k, v in rates.items()},
            "cost_idle": 1.0 - med["idle"] / med["without"], "cost_client": 1.0 - med["client"] / med["without"]}


def bench_realtime(rate: float, seconds: float, log_dir: Path, preset: str = "liu",
                   torque: float = 3300.0) -> dict:
    pr = processes.Group(log_dir)
    lis = _Listener()
    tag = f"{preset}_{rate:g}"
    try:
        c = pr.start(f"constant_{tag}", "drill_controller", "constant", "--ros-args", "-p", f"torque:={torque!r}")
        time.sleep(1.0)
        p = pr.start(f"plant_{tag}", "drill_plant", "plant", "--ros-args", "-p", f"publish_rate:={rate}",
                     "-p", f"initial_torque:={torque!r}", "-p", f"preset:={preset}")
        time.sleep(2.0)
        cpu0 = {"plant": _cpu(p.pid), "controller": _cpu(c.pid)}
        w0 = time.perf_counter()
        time.sleep(seconds)
        cpu1 = {"plant": _cpu(p.pid), "controller": _cpu(c.pid)}
        w1 = time.perf_counter()
        seqs = sorted(s for s, t in lis.states.items() if w0 <= t <= w1)
        times = np.array([lis.states[s] for s in seqs])
        # the plant's rate from its sequence numbers (robust to the listener missing a message)
        achieved = (seqs[-1] - seqs[0]) / (times[-1] - times[0])
        received = len(seqs) / (seqs[-1] - seqs[0] + 1)
        jitter = np.abs(np.diff(times) - 1.0 / rate) * 1e3
        # the plant's own publication instants (source timestamps): its period, free of the listener's scheduling
        written = np.array([lis.sent[s] for s in seqs]) * 1e-9
        pub_jitter = np.abs(np.diff(written) - 1.0 / rate) * 1e3
        lat = np.array([lis.cmds[s] - lis.states[s] for s in seqs if s in lis.cmds]) * 1e3
    finally:
        lis.close()
        pr.close()
    wall = w1 - w0
    return {"preset": preset, "rate_hz": rate, "achieved_hz": achieved, "listener_received_fraction": received,
            "period_jitter_ms": {"p50": float(np.percentile(jitter, 50)), "p99": float(np.percentile(jitter, 99)),
                                 "max": float(jitter.max())},
            "publication_jitter_ms": {"p50": float(np.percentile(pub_jitter, 50)),
                                      "p99": float(np.percentile(pub_jitter, 99)), "max": float(pub_jitter.max())},
            "state_to_command_ms": {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99))},
            "cpu_percent": {k: 100 * (cpu1[k] - cpu0[k]) / wall for k in cpu0}}


#: field strings, closed loop offline at 100 Hz: SMC-III with model inputs from the string
STRING_LENGTHS = (40.0, 20.0, 10.0, 5.0)


def _string_run(preset: str, element_length: float | None, duration: float) -> float:
    """Wall seconds of one offline SMC-III run on a string (constant 15 kN m, SMC-III from 5 s)."""
    from drill_controller.model_inputs import with_model_inputs
    p = load_parameters(preset, **({"element_length": element_length} if element_length else {}))
    law = make_law("smc3", with_model_inputs("smc3", {"target_speed": 8.0}, p))
    spec = LoopSpec(p, [make_law("constant", {"torque": 15000.0 if p.string else 3300.0}), law],
                    ((0.0, 0), (5.0, 1)), ())
    t0 = time.perf_counter()
    run = run_batch([spec], duration, 0.01).run(0)
    wall = time.perf_counter() - t0
    if run.status != "completed":
        raise RuntimeError(f"{preset} at {element_length} m: run {run.status}")
    return wall


def bench_strings(smoke: bool, log_dir: Path) -> dict:
    """Field strings: offline speed vs real time and vs element length; the plant node at 100 Hz."""
    duration = 5.0 if smoke else 60.0
    reps = 1 if smoke else 3
    out: dict = {"duration_s": duration, "elements": {}}
    liu = spread(timed(lambda: _string_run("liu", None, duration), reps))
    out["liu_wall_s"] = liu
    for el in STRING_LENGTHS[:2] if smoke else STRING_LENGTHS:
        w = spread(timed(lambda: _string_run("well_a", el, duration), reps))
        bodies = load_parameters("well_a", element_length=el).n_pipes + 3
        out["elements"][f"{el:g}"] = {"bodies": bodies, "wall_s": w, "real_time_factor": duration / w["median"],
                                      "wall_s_per_sim_s": w["median"] / duration,
                                      "ratio_vs_liu": w["median"] / liu["median"]}
    ten = out["elements"].get("10", out["elements"][next(iter(out["elements"]))])
    out["well_a_10m_real_time_factor"] = ten["real_time_factor"]
    out["realtime_well_a"] = bench_realtime(100.0, 2.0 if smoke else 10.0, log_dir, "well_a", 15000.0)
    return out


def bench_recorder(smoke: bool, out: Path) -> dict:
    from drill_bringup.scenario import scenario_from_dict
    from drill_bringup.scenario_runner import run_scenario
    from drill_tools.bag import bag_summary
    duration = 3.0 if smoke else 20.0
    sc = scenario_from_dict({"name": "bench_1khz", "duration": duration, "control_period": 0.001,
                             "controllers": {"constant": {"law": "constant"}},
                             "timeline": [{"time": 0.0, "activate": "constant"}]})
    bag = out / "bench_1khz"
    t0 = time.perf_counter()
    run_scenario(sc, "lockstep", bag)
    wall = time.perf_counter() - t0
    summ = bag_summary(bag)
    expected = int(round(duration / 0.001)) + 1
    import re
    log = (bag.parent / f"{bag.name}_logs" / "plant.log").read_text()
    recording_rate = float(re.search(r"\(([\d.]+) steps/s\)", log).group(1))
    size = sum(f.stat().st_size for f in bag.glob("*.mcap"))
    return {"duration_s": duration, "states_recorded": summ["topics"]["/drill/state"],
            "states_published": expected, "commands_recorded": summ["topics"]["/drill/torque_cmd"],
            "lost": expected - summ["topics"]["/drill/state"],
            "messages_per_wall_s": summ["messages"] / wall, "lockstep_steps_per_s_while_recording": recording_rate,
            "bag_bytes_per_sim_minute_1khz": size / duration * 60}


def bench_report(smoke: bool, out: Path) -> dict:
    """Report time for a 300 s bag (written from an offline run, 100 Hz), vs reading alone."""
    from rclpy.serialization import serialize_message
    from drill_msgs.msg import DrillState, TorqueCommand
    from drill_tools.bag import BagWriter, read_messages
    from drill_tools.report import main as report_main
    duration = 30.0 if smoke else 300.0
    r = simulate(load_parameters("liu"), torque_source(make_law("smc3")), duration, 0.01)
    bag = out / "bench_report"
    w = BagWriter(bag)
    w.add_topic("/drill/state", "drill_msgs/msg/DrillState")
    w.add_topic("/drill/torque_cmd", "drill_msgs/msg/TorqueCommand")
    for k, t in enumerate(r.time):
        s = DrillState(sequence=k, angles=r.angles[k].tolist(), velocities=r.velocities[k].tolist(),
                       table_speed=float(r.table_speed[k]), bit_speed=float(r.bit_speed[k]),
                       friction_phase=int(r.phase[k]), active_controller="smc3")
        s.header.stamp.sec, s.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9)) % 10**9
        c = TorqueCommand(state_sequence=k, torque=float(r.torque[k]), controller="smc3")
        ns = int(t * 1e9)
        w.write("/drill/state", serialize_message(s), ns)
        w.write("/drill/torque_cmd", serialize_message(c), ns)
    w.close()
    read = timed(lambda: sum(1 for _ in read_messages(bag)), 1, 0)[0]
    rep = timed(lambda: report_main([str(bag), "--out", str(out / "bench_report_out"), "--target-speed", "3"]), 1, 0)[0]
    return {"duration_s": duration, "report_s": rep, "read_only_s": read, "ratio": rep / read}


def bench_memory(smoke: bool, log_dir: Path) -> dict:
    import psutil
    sim_minutes = 0.2 if smoke else 10.0
    pr = processes.Group(log_dir)
    samples: dict[str, list[tuple[float, float]]] = {"plant": [], "controller": [], "recorder": []}
    try:
        rec = pr.start("recorder_mem", "drill_tools", "record", "--ros-args", "-p",
                       f"bag:={log_dir / 'bench_memory_bag'}")
        c = pr.start("constant_mem", "drill_controller", "constant")
        time.sleep(1.0)
        p = pr.start("plant_mem", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep",
                     "-p", f"duration:={sim_minutes * 60}", "-p", "initial_torque:=3300.0")
        t0 = time.perf_counter()
        while p.poll() is None:
            for tag, proc in (("plant", p), ("controller", c), ("recorder", rec)):
                try:
                    samples[tag].append((time.perf_counter() - t0, psutil.Process(proc.pid).memory_info().rss))
                except psutil.NoSuchProcess:
                    pass
            time.sleep(0.5)
        wall = time.perf_counter() - t0
    finally:
        pr.close()
    res = {"sim_minutes": sim_minutes, "wall_s": wall}
    for tag, s in samples.items():
        a = np.array(s)
        if len(a) < 4:
            continue
        half = a[len(a) // 3:]  # after start-up
        slope = np.polyfit(half[:, 0], half[:, 1], 1)[0]  # bytes per wall second
        res[tag] = {"peak_rss_mb": float(a[:, 1].max() / 2**20),
                    "growth_mb_per_sim_minute": float(slope * wall / sim_minutes / 2**20)}
    return res


TARGETS = [
    ("batched SMC-III closed loop, B = 1000, 200 s, 10 ms [sim s / wall s]", lambda r: r["offline"]["batch"]["sim_s_per_wall_s"], ">= 10000", lambda v: v >= 10000),
    ("one SMC-III run, 200 s at 1 kHz [s]", lambda r: r["offline"]["1000 Hz smc3"]["ours_s"]["median"], "<= 1 s", lambda v: v <= 1.0),
    ("atlas of 10,000 SMC-III runs, 2 workers, start-up included [s]", lambda r: r["atlas"]["wall_s"], "<= 180 s", lambda v: v <= 180.0),
    ("default Fig. 4 diagram", lambda r: r["fig4"]["wall_s"], "<= 120 s", lambda v: v <= 120.0),
    ("lockstep control steps per second", lambda r: r["lockstep"]["lockstep_steps_per_s"], ">= 1000", lambda v: v >= 1000),
    ("lockstep / ping-pong", lambda r: r["lockstep"]["ratio"], ">= 0.5", lambda v: v >= 0.5),
    ("recorder loss at 1 kHz (states)", lambda r: r["recorder"]["lost"], "0", lambda v: v == 0),
    ("lockstep slowdown with `live`, no client", lambda r: r["live"]["cost_idle"], "<= 10 %", lambda v: v <= 0.10),
    ("lockstep slowdown with `live`, one client", lambda r: r["live"]["cost_client"], "<= 25 %", lambda v: v <= 0.25),
    ("well_a (10 m elements) closed loop at 100 Hz, one core [x real time]",
     lambda r: r["strings"]["well_a_10m_real_time_factor"], ">= 100", lambda v: v >= 100),
    ("plant node on well_a, 100 Hz realtime: publication period jitter p99 [ms]",
     lambda r: r["strings"]["realtime_well_a"]["publication_jitter_ms"]["p99"], "< 2 ms", lambda v: v < 2.0),
]


def write_doc(r: dict, out: Path, smoke: bool, command: str) -> Path:
    m = r["machine"]
    o = r["offline"]
    L = [f"# Benchmarks{' (SMOKE RUN: tiny sizes, not representative)' if smoke else ''}", "",
         f"Generated by `{command}` on {m['date']}: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
         f"rclpy {m['versions']['ros-rclpy']}, rmw_fastrtps_cpp {m['versions']['ros-rmw-fastrtps-cpp']}, "
         f"Fast DDS {m['versions']['ros-fastdds']}, numpy {m['versions']['numpy']}. Medians of repetitions after "
         "a warm-up where stated (min-max in brackets); every ratio is against a baseline measured in the same run. "
         "Raw numbers: `benchmarks.json`." + (
             f" Stages {', '.join(m['stages_measured_on_this_date'])} measured on this date "
             f"(`--stages`), the others in the full run of {m['other_stages_from']}."
             if m.get("stages_measured_on_this_date") else ""), "", "## Targets", "", "| figure | measured | target | met |", "|---|---|---|---|"]
    for name, get, target, ok in TARGETS:
        v = get(r)
        verdict = "not judged (smoke sizes)" if smoke else ("yes" if ok(v) else "**no**")
        L.append(f"| {name} | {v:.4g} | {target} | {verdict} |")
    L += ["", "## Offline closed loop (Liu n = 1, SMC-III, zero-order hold)", "",
          "One closed-loop cycle, compiled (`drill_plant/closed_loop.py`, `_hybrid_core.c`): the integrator "
          "and the law kernels in one loop, no Python per step. Baselines in the same run: the same law "
          "sampled from Python each period through the same cycle (the single-run path before), the numpy "
          "integrator in a Python loop, scipy `solve_ivp` (DOP853) with events (at 1 kHz timed over a tenth "
          "of the run and scaled).", "",
          "| run | ours [s] | Python-sampled [s] | numpy path [s] | scipy [s] | vs Python-sampled | vs numpy | vs scipy |",
          "|---|---|---|---|---|---|---|---|"]
    for key in ("1000 Hz smc3", "100 Hz smc3"):
        x = o[key]
        L.append(f"| {x['duration_s']:g} s at {key.split(' smc3')[0]} | {x['ours_s']['median']:.3g} "
                 f"[{x['ours_s']['min']:.3g}-{x['ours_s']['max']:.3g}] | {x['python_sampled_s']:.3g} | "
                 f"{x['numpy_path_s']:.3g} | {x['scipy_solve_ivp_s']:.3g} | {x['speedup_vs_python_sampled']:.1f}x | "
                 f"{x['speedup_vs_numpy']:.1f}x | {x['speedup_vs_scipy']:.0f}x |")
    b = o["batch"]
    L += ["", f"Batched: {b['batch']} SMC-III runs of {b['duration_s']:g} s (control period and step 10 ms; true "
          "J_t, k_p, WOB and the target speed drawn per run, constant 3,300 N m until 33 s), one thread: "
          f"**{b['sim_s_per_wall_s']:,.0f} simulated s per wall s** ({b['wall_s']:.1f} s wall, "
          f"{b['completed']} of {b['batch']} runs completed); the Python-sampled single-run path does "
          f"{b['single_python_sampled_sim_s_per_wall_s']:,.0f} (ratio **{b['ratio_vs_single_path']:.0f}x**), scipy "
          f"{b['scipy_sim_s_per_wall_s']:,.0f} (ratio {b['ratio_vs_scipy']:.0f}x). The runs of a batch are "
          "independent, so the loop takes them one after another (each through all its periods) and "
          "releases the GIL: threads (a Dask worker's) run batches in parallel.", "",
          f"Open-loop batch (numpy integrator, {o['open_loop_batch']['batch']} constant-torque runs of "
          f"{o['open_loop_batch']['duration_s']:g} s, the Fig. 4 sweep): "
          f"{o['open_loop_batch']['sim_s_per_wall_s']:,.0f} simulated s per wall s. Default Fig. 4 "
          f"(1,880 runs of 300 s, 2 processes): {r['fig4']['wall_s']:.1f} s.", "",
          "## Robustness atlas", "",
          f"`run_atlas` of {r['atlas']['runs']:,} SMC-III runs (Liu within the Table-2 bounds, Fig. 9 timeline, 200 s, "
          f"10 ms) on a LocalCluster of {r['atlas']['workers']} worker processes, cluster start-up and CSV included: "
          f"**{r['atlas']['wall_s']:.1f} s** ({r['atlas']['runs_per_s']:.0f} runs/s; {r['atlas']['settled']:,} settled). "
          f"The same runs one at a time: {r['atlas']['single_compiled_s_per_run'] * 1e3:.1f} ms each through the "
          f"compiled single-run path (ratio **{r['atlas']['ratio_vs_single_compiled']:.1f}x**), "
          f"{r['atlas']['single_python_sampled_s_per_run']:.2f} s each through the Python-sampled path "
          f"(ratio {r['atlas']['ratio_vs_single_python_sampled']:.0f}x).", "",
          "## ROS graph", ""]
    ls = r["lockstep"]
    L += [f"Lockstep (plant + constant controller, {ls['steps']} steps): "
          f"**{ls['lockstep_steps_per_s']:.0f} steps/s**; bare two-process ping-pong with the same messages: "
          f"{ls['pingpong_round_trips_per_s']:.0f} round trips/s; ratio **{ls['ratio']:.2f}**. The plant times its "
          "own steps (first state to last) and nothing else listens; every further subscriber shares the two "
          f"cores: with the recorder the same loop runs at {r['recorder']['lockstep_steps_per_s_while_recording']:.0f} "
          "steps/s (1 kHz states, below).", ""]
    lv = r["live"]
    ss = lv["steps_per_s"]
    L += [f"Live view (`live`, Foxglove WebSocket): the same lockstep loop ({lv['steps']} steps, {lv['reps']} "
          "interleaved repetitions each, medians): "
          f"without `live` {ss['without']['median']:.0f} steps/s, with `live` and no client {ss['idle']['median']:.0f} "
          f"(slowdown **{lv['cost_idle']:.1%}**), with one client subscribed to every channel "
          f"{ss['client']['median']:.0f} (slowdown **{lv['cost_client']:.1%}**). The client is the test suite's "
          "websockets client in the benchmark process, on the same two cores. Spread (min-max steps/s): without "
          f"{ss['without']['min']:.0f}-{ss['without']['max']:.0f}, idle {ss['idle']['min']:.0f}-{ss['idle']['max']:.0f}, "
          f"client {ss['client']['min']:.0f}-{ss['client']['max']:.0f}. With no client `live` subscribes to no "
          "control stream, so the loop does the same work as without it: a slowdown below zero is that spread. "
          "With a client the plant starts (`wait_for_start`) once the view has matched its state writer.", "",
          "| realtime | achieved | period jitter p50 / p99 / max [ms] | state->command p50 / p99 [ms] | CPU plant / controller |",
          "|---|---|---|---|---|"]
    for rt in r["realtime"]:
        j, lat, cpu = rt["period_jitter_ms"], rt["state_to_command_ms"], rt["cpu_percent"]
        L.append(f"| {rt['rate_hz']:g} Hz | {rt['achieved_hz']:.1f} Hz | {j['p50']:.3f} / {j['p99']:.3f} / {j['max']:.3f} "
                 f"| {lat['p50']:.3f} / {lat['p99']:.3f} | {cpu['plant']:.0f} % / {cpu['controller']:.0f} % |")
    st = r["strings"]
    L += ["", "## Field strings", "",
          f"SMC-III on `well_a` (2,500 m, survey to 60 deg, side friction, fluid damping; model inputs by "
          f"`drill_controller.model_inputs`), constant 15 kN m then SMC-III at 8 rad/s from 5 s, "
          f"{st['duration_s']:g} s at 100 Hz through the compiled closed loop, one thread; baseline in the same "
          f"run: the same loop on the paper's 4-body string, {st['liu_wall_s']['median'] * 1e3:.1f} ms. DrillPyze "
          "(published, FIELD.md): 85x real time at 334 cells on 2 cores.", "",
          "| element length [m] | bodies | wall per simulated s [ms] | x real time | vs the paper's string |",
          "|---|---|---|---|---|"]
    for el, e in st["elements"].items():
        L.append(f"| {el} | {e['bodies']} | {e['wall_s_per_sim_s'] * 1e3:.2f} | {e['real_time_factor']:.0f}x "
                 f"| {e['ratio_vs_liu']:.0f}x slower |")
    rw = st["realtime_well_a"]
    pj, aj = rw["publication_jitter_ms"], rw["period_jitter_ms"]
    L += ["", f"The plant node on `well_a` at 100 Hz realtime with a constant-torque controller: achieved "
          f"{rw['achieved_hz']:.1f} Hz; jitter of the period between the plant's own writes of successive states "
          f"(their DDS source timestamps) p50 / p99 / max {pj['p50']:.3f} / {pj['p99']:.3f} / {pj['max']:.3f} ms; "
          f"of their arrival at a listener in the benchmark process {aj['p50']:.3f} / {aj['p99']:.3f} / "
          f"{aj['max']:.3f} ms (that one adds the listener's own scheduling); CPU of the plant "
          f"{rw['cpu_percent']['plant']:.0f} %."]
    rec, rep, mem = r["recorder"], r["report"], r["memory"]
    L += ["", "Jitter and latency are measured at a third process (receive times), so they include its own "
          "scheduling.", "", "## Recorder and reports", "",
          f"1 kHz lockstep run of {rec['duration_s']:g} s: {rec['states_recorded']} of {rec['states_published']} states and "
          f"{rec['commands_recorded']} commands in the bag (lost: **{rec['lost']}**); "
          f"{rec['messages_per_wall_s']:.0f} messages per wall second; "
          f"{rec['bag_bytes_per_sim_minute_1khz'] / 2**20:.2f} MiB per simulated minute at 1 kHz.", "",
          f"Report of a {rep['duration_s']:g} s bag (100 Hz): {rep['report_s']:.2f} s, vs {rep['read_only_s']:.2f} s to "
          f"decode the bag alone (ratio {rep['ratio']:.2f}).", "", "## Memory", "",
          f"Lockstep run of {mem['sim_minutes']:g} simulated minutes ({mem['wall_s']:.0f} s wall), RSS sampled every 0.5 s:", "",
          "| process | peak RSS [MiB] | growth [MiB per simulated minute] |", "|---|---|---|"]
    for tag in ("plant", "controller", "recorder"):
        if tag in mem:
            L.append(f"| {tag} | {mem[tag]['peak_rss_mb']:.1f} | {mem[tag]['growth_mb_per_sim_minute']:.3f} |")
    path = out / ("benchmarks_smoke.md" if smoke else "benchmarks.md")
    path.write_text("\n".join(L) + "\n")
    return path


@interruptible("bench", "its processes are stopped")
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--out", default="docs")
    ap.add_argument("--stages", default="", help="comma-separated stages to measure again; the others are "
                                                  "taken from the existing benchmarks.json (and the doc says so)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="drill_bench_"))
    r: dict = {"machine": machine()}
    steps = [("offline", lambda: bench_offline(args.smoke)),
             ("atlas", lambda: bench_atlas(args.smoke, work)),
             ("fig4", lambda: bench_fig4(args.smoke, work)),
             ("lockstep", lambda: bench_lockstep(args.smoke, work)),
             ("live", lambda: bench_live(args.smoke, work)),
             ("realtime", lambda: [bench_realtime(hz, 2.0 if args.smoke else 10.0, work) for hz in (100.0, 1000.0)]),
             ("recorder", lambda: bench_recorder(args.smoke, work)), ("report", lambda: bench_report(args.smoke, work)),
             ("memory", lambda: bench_memory(args.smoke, work)),
             ("strings", lambda: bench_strings(args.smoke, work))]
    json_path = out / ("benchmarks_smoke.json" if args.smoke else "benchmarks.json")
    if args.stages:
        chosen = set(args.stages.split(","))
        unknown = sorted(chosen - {n for n, _ in steps})
        if unknown:
            print(f"bench: unknown stage(s) {unknown}; stages: {[n for n, _ in steps]}", file=sys.stderr)
            return 2
        previous = json.loads(json_path.read_text())
        r.update({k: v for k, v in previous.items() if k not in chosen and k != "machine"})
        r["machine"]["stages_measured_on_this_date"] = sorted(chosen)
        r["machine"]["other_stages_from"] = previous["machine"].get("date")
        steps = [(n, fn) for n, fn in steps if n in chosen]
    bar = Progress("bench", len(steps), "stages")
    for name, fn in steps:
        t0 = time.perf_counter()
        r[name] = fn()
        bar.advance()
        if not bar.enabled:  # a log: one line per stage instead of the bar
            print(f"[bench] {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    command = "ros2 run drill_studies bench" + (" --smoke" if args.smoke else "") + " (make bench)"
    json_path.write_text(json.dumps(r, indent=1))
    print(write_doc(r, out, args.smoke, command))
    return 0


if __name__ == "__main__":
    sys.exit(main())
