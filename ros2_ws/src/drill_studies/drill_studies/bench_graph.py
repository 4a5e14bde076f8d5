"""Benchmark stages through the ROS graph: lockstep rate, the live view, realtime jitter, strings,
the recorder, the report, memory. Each returns its measurements and the baseline of the same
run."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from drill_controller.base import torque_source
from drill_controller.registry import make_law
from drill_plant.closed_loop import LoopSpec, run_batch
from drill_plant.parameters import load_parameters
from drill_plant.simulate import simulate
from drill_plant.step_timing import parse_described

from drill_bringup import processes


from .bench_offline import spread, timed  # noqa: F401


# -- ROS graph --------------------------------------------------------------------
def _cpu(pid: int) -> float:
    import psutil
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


class ViewHeardNoStates(RuntimeError):
    """The live view sent on (almost) none of a run's states while it sent on its commands."""


def _lockstep_rate(log_dir: Path, steps: int, tag: str = "", live: str = "",
                   executor: str = "single_threaded", cpu: dict | None = None,
                   command_filter: str = "auto") -> float:
    """Steps per second of a lockstep plant + constant controller (the plant times its own steps).

    ``live``: also run the live view, with no client (``"idle"``) or one client subscribed to
    every channel (``"client"``). ``executor``: the controller's (its ``executor`` parameter).
    ``cpu``: filled with the CPU time [s] the view's process (``live``) and this process (the
    client, ``bench``) used from the plant's start to its end, and that wall time (``wall``).
    ``command_filter``: the plant's parameter (``always``: its content filter from the start).
    """
    import re

    import psutil

    from drill_tools.foxglove_client import FoxgloveClient, wait_for_live_url
    from drill_tools.listener import Listener
    from drill_tools.live_view import CHANNELS
    pr = processes.Group(log_dir)
    client = None
    try:
        pr.start(f"constant{tag}", "drill_controller", "constant", "--ros-args", "-p",
                 f"executor:={executor}")
        if live:
            proc = pr.start(f"live{tag}", "drill_tools", "live", "--port", "0")
            url = wait_for_live_url(lambda: pr.log(f"live{tag}"), proc)
            if live == "client":
                client = FoxgloveClient(url)
                client.wait_for(lambda: set(client.topics()) >= set(CHANNELS), 30,
                                "the advertised channels")
                client.subscribe(sorted(client.topics()))
                # the view reads the states once it has handled the subscription: only then the
                # plant
                client.wait_for(lambda: any(m["stream"] == "/drill/state" and m["reading"]
                                            for _, m in client.received("/drill/live/streams")),
                                30, "the view reading /drill/state")
        # the plant waits for its controller, not for a spectator: a 0.5 s run once ended, with one
        # core busy, before the view had matched the new plant's state writer (it sent on commands
        # and no state). With a client the run starts once the view says it reads the plant's
        # states.
        waiting = ["-p", "wait_for_start:=true"] if client is not None else []
        used = {"live": psutil.Process(proc.pid) if live else None, "bench": psutil.Process()}
        before = {k: sum(p.cpu_times()[:2]) for k, p in used.items() if p is not None}
        wall0 = time.perf_counter()
        plant = (pr.start(f"plant{tag}", "drill_plant", "plant", "--ros-args", "-p",
                          "clock_mode:=lockstep", "-p", f"duration:={steps * 0.01}", "-p",
                          "initial_torque:=3300.0", "-p", f"command_filter:={command_filter}",
                          *waiting))
        if client is not None:
            client.wait_for(lambda: client.stream_publishers("/drill/state") == 1, 60,
                            "the view matched to the plant's states")
            starter = Listener({}, name="bench_starter")
            try:
                if not starter.start_plant():
                    raise RuntimeError("the plant refused /drill/start")
            finally:
                starter.close()
        plant.wait(240)
        if cpu is not None:
            cpu.update({k: sum(used[k].cpu_times()[:2]) - v for k, v in before.items()},
                       wall=time.perf_counter() - wall0)
        if client is not None:
            # what a viewer sees of the run: the states the view sent on, as they arrive
            try:
                client.wait_for(lambda: len(client.messages["/drill/state"]) >= min(
                    steps // 10, 100), 30, "the live client's states")
            except TimeoutError:
                raise ViewHeardNoStates(
                    f"the view sent on {len(client.messages['/drill/state'])} states and "
                    f"{len(client.messages['/drill/torque_cmd'])} commands of "
                    f"{steps + 1}") from None
    finally:
        if client is not None:
            client.close()
        pr.close()
    found = re.search(r"\(([\d.]+) steps/s\)", (log_dir / f"plant{tag}.log").read_text())
    return float(found.group(1))


def bench_lockstep(smoke: bool, log_dir: Path, repetitions: int = 5) -> dict:
    """Lockstep plant + constant controller, nothing else listening, vs a bare ping-pong of the
    same messages waited for by rclpy's executor and by a wait set of the one subscription; the
    same loop with the plant's content filter on from the start (``command_filter:=always``, what
    a run with a second command writer pays) vs the wait-set ping-pong with that filter;
    ``repetitions`` interleaved runs of each, medians and spreads; and a command's publish call
    by its reader's content filter (:func:`drill_studies.pingpong.write_us`)."""
    from .pingpong import FILTERS, round_trips, write_us
    steps = 300 if smoke else 3000
    runs: dict[str, list[float]] = {"lockstep": [], "lockstep_events": [], "executor": [],
                                    "wait_set": [], "lockstep_filtered": [],
                                    "wait_set_filtered": []}
    split: dict[str, list[float]] = {}
    for rep in range(1 if smoke else repetitions):
        runs["lockstep"].append(_lockstep_rate(log_dir, steps, f"_rep{rep}"))
        plant_log = (log_dir / f"plant_rep{rep}.log").read_text()
        for key, value in parse_described(plant_log).items():
            split.setdefault(key, []).append(value)
        runs["lockstep_events"].append(_lockstep_rate(log_dir, steps, f"_events{rep}",
                                                      executor="events"))
        for wait in ("executor", "wait_set"):
            runs[wait].append(round_trips(steps, wait))
        runs["lockstep_filtered"].append(_lockstep_rate(log_dir, steps, f"_filtered{rep}",
                                                        command_filter="always"))
        runs["wait_set_filtered"].append(round_trips(steps, "wait_set", filtered=True))
    writes: dict[str, list[float]] = {kind: [] for kind in FILTERS}
    for _rep in range(1 if smoke else 3):
        for kind in FILTERS:
            writes[kind].append(write_us(200 if smoke else 2000, kind))
    med = {k: float(np.median(v)) for k, v in runs.items()}
    return {"steps": steps, "runs": runs, "lockstep_steps_per_s": med["lockstep"],
            # a command's publish call to one reader, by the reader's content filter [us]
            "command_write_us": {k: spread(v) for k, v in writes.items()},
            "lockstep_events_steps_per_s": med["lockstep_events"],
            "pingpong_round_trips_per_s": med["executor"],
            "pingpong_wait_set_round_trips_per_s": med["wait_set"],
            "ratio": med["lockstep"] / med["executor"],
            "ratio_wait_set": med["lockstep"] / med["wait_set"],
            # each repetition's loops run one after the other: their ratio cancels the drift of
            # this machine's speed between repetitions
            "ratio_wait_set_per_repetition": [a / b for a, b in zip(runs["lockstep"],
                                                                    runs["wait_set"])],
            "pingpong_wait_set_filtered_round_trips_per_s": med["wait_set_filtered"],
            "lockstep_filtered_steps_per_s": med["lockstep_filtered"],
            # the filtered loop against the filtered ping-pong: like with like
            "ratio_wait_set_filtered": med["lockstep_filtered"] / med["wait_set_filtered"],
            # the ping-pong through the plant's filter against the bare one
            "filtered_pingpong_over_bare": med["wait_set_filtered"] / med["wait_set"],
            # the loop with its filter on against the loop without it
            "filtered_loop_over_loop": med["lockstep_filtered"] / med["lockstep"],
            "ratio_filtered_wait_set": med["lockstep_filtered"] / med["wait_set"],
            "ratio_wait_set_events": med["lockstep_events"] / med["wait_set"],
            # the plant's own clock: each step's answer time and own work, medians over the runs
            "step_split_us": {k: float(np.median(v)) for k, v in split.items()}}


def bench_live(smoke: bool, log_dir: Path) -> dict:
    """The lockstep loop without ``live``, with it and no client, with one client; interleaved
    repetitions."""
    steps, reps = (300, 1) if smoke else (3000, 5)
    rates: dict[str, list[float]] = {"without": [], "idle": [], "client": []}
    shares: dict[str, list[float]] = {}
    for rep in range(reps):
        for mode in rates:
            cpu: dict = {}
            rates[mode].append(_lockstep_rate(log_dir, steps, f"_{mode}{rep}", ""
                                              if mode == "without" else mode, cpu=cpu))
            for who in ("live", "bench"):
                if who in cpu:
                    shares.setdefault(f"{who}_{mode}", []).append(cpu[who] / cpu["wall"])
    med = {k: float(np.median(v)) for k, v in rates.items()}
    return {"steps": steps, "reps": reps, "steps_per_s": {k: spread(v) for k, v in rates.items()},
            "cost_idle": 1.0 - med["idle"] / med["without"],
            "cost_client": 1.0 - med["client"] / med["without"],
            # share of a core each used over the plant's run (its start-up included), medians
            "cpu_share": {k: float(np.median(v)) for k, v in shares.items()}}


def bench_realtime(rate: float, seconds: float, log_dir: Path, preset: str = "liu",
                   torque: float = 3300.0, plant_args: tuple[str, ...] = (),
                   label: str = "") -> dict:
    """A realtime plant at ``rate`` [Hz] with a constant controller: achieved rate, jitter,
    latency, CPU (``plant_args``: more ``-p name:=value`` of the plant)."""
    from drill_msgs.msg import DrillState, TorqueCommand
    from drill_plant.qos import WATCH_QOS
    from drill_tools.listener import Listener
    pr = processes.Group(log_dir)
    lis = Listener({"/drill/state": (DrillState, WATCH_QOS),
                    "/drill/torque_cmd": (TorqueCommand, WATCH_QOS)}, name="bench_listener")
    tag = f"{preset}_{rate:g}{label}"
    try:
        c = pr.start(f"constant_{tag}", "drill_controller", "constant", "--ros-args", "-p",
                     f"torque:={torque!r}")
        p = (pr.start(f"plant_{tag}", "drill_plant", "plant", "--ros-args", "-p",
                      f"publish_rate:={rate}", "-p", f"initial_torque:={torque!r}", "-p",
                      f"preset:={preset}", *plant_args))
        # measured once the loop runs: a second of states answered after the first answer
        lis.wait_for(lambda: len(lis.get("/drill/torque_cmd")) > rate, 60,
                     "a second of answered states")
        cpu0 = {"plant": _cpu(p.pid), "controller": _cpu(c.pid)}
        w0 = time.perf_counter()
        time.sleep(seconds)  # the measurement window itself
        cpu1 = {"plant": _cpu(p.pid), "controller": _cpu(c.pid)}
        w1 = time.perf_counter()
        states, sent, cmds = {}, {}, {}
        for m, t, w in zip(lis.get("/drill/state"), lis.receive_times("/drill/state"),
                           lis.write_times("/drill/state")):
            states.setdefault(m.sequence, t)
            sent.setdefault(m.sequence, w)
        # the states the plant flagged as taken late (its own overruns), in the window
        overruns = sum(1 for m, t in zip(lis.get("/drill/state"),
                                         lis.receive_times("/drill/state"))
                       if w0 <= t <= w1 and m.faults & DrillState.FAULT_OVERRUN)
        for m, t in zip(lis.get("/drill/torque_cmd"), lis.receive_times("/drill/torque_cmd")):
            cmds.setdefault(m.state_sequence, t)
        seqs = sorted(s for s, t in states.items() if w0 <= t <= w1)
        times = np.array([states[s] for s in seqs])
        # the plant's rate from its sequence numbers (robust to the listener missing a message)
        achieved = (seqs[-1] - seqs[0]) / (times[-1] - times[0])
        received = len(seqs) / (seqs[-1] - seqs[0] + 1)
        jitter = np.abs(np.diff(times) - 1.0 / rate) * 1e3
        # the plant's own publication instants (source timestamps): its period, free of the
        # listener's scheduling
        written = np.array([sent[s] for s in seqs])
        pub_jitter = np.abs(np.diff(written) - 1.0 / rate) * 1e3
        lat = np.array([cmds[s] - states[s] for s in seqs if s in cmds]) * 1e3
    finally:
        lis.close()
        pr.close()
    wall = w1 - w0
    return {"preset": preset, "rate_hz": rate, "achieved_hz": achieved,
            "overrun_states": overruns,
            "listener_received_fraction": received,
            "period_jitter_ms": {"p50": float(np.percentile(jitter, 50)), "p99": float(
                np.percentile(jitter, 99)), "max": float(jitter.max())},
            "publication_jitter_ms": {"p50": float(np.percentile(pub_jitter, 50)),
                                      "p99": float(np.percentile(pub_jitter, 99)),
                                      "max": float(pub_jitter.max())},
            "state_to_command_ms": {"p50": float(np.percentile(lat, 50)),
                                    "p99": float(np.percentile(lat, 99))}, "cpu_percent": {
                                        k: 100 * (cpu1[k] - cpu0[k]) / wall for k in cpu0}}


#: the realtime options measured at 1 kHz: (label, plant parameters)
REALTIME_OPTIONS = (("none", ()), ("cpu_affinity 1", ("-p", "cpu_affinity:=1")),
                    ("gc freeze", ("-p", "gc:=freeze")),
                    ("SCHED_FIFO 50", ("-p", "realtime_priority:=50")),
                    ("all three", ("-p", "cpu_affinity:=1", "-p", "gc:=freeze", "-p",
                                   "realtime_priority:=50")))


def bench_realtime_options(smoke: bool, log_dir: Path) -> list[dict]:
    """The 1 kHz realtime plant with each option of :data:`REALTIME_OPTIONS`, on a quiet machine,
    then without and with all of them while one core is kept busy (``while True: pass``)."""
    import subprocess
    import sys
    seconds = 2.0 if smoke else 10.0
    out = []
    for label, args in REALTIME_OPTIONS:
        out.append({"options": label, "load": "quiet", **bench_realtime(
            1000.0, seconds, log_dir, plant_args=args, label="_" + label.replace(" ", "_"))})
    for label, args in (REALTIME_OPTIONS[0], REALTIME_OPTIONS[-1]):
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            out.append({"options": label, "load": "one core busy", **bench_realtime(
                1000.0, seconds, log_dir, plant_args=args,
                label="_busy_" + label.replace(" ", "_"))})
        finally:
            processes.stop(hog)
    return out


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
    """Field strings: offline speed vs real time and vs element length; the plant node at 100
    Hz."""
    duration = 5.0 if smoke else 60.0
    reps = 1 if smoke else 3
    out: dict = {"duration_s": duration, "elements": {}}
    liu = spread(timed(lambda: _string_run("liu", None, duration), reps))
    out["liu_wall_s"] = liu
    for el in STRING_LENGTHS[:2] if smoke else STRING_LENGTHS:
        w = spread(timed(lambda: _string_run("well_a", el, duration), reps))
        bodies = load_parameters("well_a", element_length=el).n_pipes + 3
        out["elements"][f"{el:g}"] = {"bodies": bodies, "wall_s": w,
                                      "real_time_factor": duration / w["median"],
                                      "wall_s_per_sim_s": w["median"] / duration,
                                      "ratio_vs_liu": w["median"] / liu["median"]}
    ten = out["elements"].get("10", out["elements"][next(iter(out["elements"]))])
    out["well_a_10m_real_time_factor"] = ten["real_time_factor"]
    out["realtime_well_a"] = bench_realtime(100.0, 2.0 if smoke else 10.0, log_dir, "well_a",
                                            15000.0)
    return out


def bench_recorder(smoke: bool, out: Path) -> dict:
    """A 1 kHz lockstep run recorded: states and commands lost, bag size, the loop's rate."""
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
            "messages_per_wall_s": summ["messages"] / wall,
            "lockstep_steps_per_s_while_recording": recording_rate,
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
        s = DrillState(sequence=k, angles=r.angles[k].tolist(),
                       velocities=r.velocities[k].tolist(), table_speed=float(r.table_speed[k]),
                       bit_speed=float(r.bit_speed[k]), friction_phase=int(r.phase[k]),
                       active_controller="smc3")
        s.header.stamp.sec, s.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9)) % 10**9
        c = TorqueCommand(state_sequence=k, torque=float(r.torque[k]), controller="smc3")
        ns = int(t * 1e9)
        w.write("/drill/state", serialize_message(s), ns)
        w.write("/drill/torque_cmd", serialize_message(c), ns)
    w.close()
    read = timed(lambda: sum(1 for _ in read_messages(bag)), 1, 0)[0]
    rep = timed(lambda: report_main([str(bag), "--out", str(out / "bench_report_out"),
                                     "--target-speed", "3"]), 1, 0)[0]
    return {"duration_s": duration, "report_s": rep, "read_only_s": read, "ratio": rep / read}


def bench_memory(smoke: bool, log_dir: Path) -> dict:
    """RSS of plant, controller and recorder over a long lockstep run: peak and growth."""
    import psutil
    sim_minutes = 0.2 if smoke else 10.0
    pr = processes.Group(log_dir)
    samples: dict[str, list[tuple[float, float]]] = {"plant": [], "controller": [], "recorder": []}
    try:
        rec = pr.start("recorder_mem", "drill_tools", "record", "--ros-args", "-p",
                       f"bag:={log_dir / 'bench_memory_bag'}")
        c = pr.start("constant_mem", "drill_controller", "constant")
        # the lockstep plant waits for its controller in the graph
        p = (pr.start("plant_mem", "drill_plant", "plant", "--ros-args", "-p",
                      "clock_mode:=lockstep", "-p", f"duration:={sim_minutes * 60}", "-p",
                      "initial_torque:=3300.0"))
        t0 = time.perf_counter()
        while p.poll() is None:
            for tag, proc in (("plant", p), ("controller", c), ("recorder", rec)):
                try:
                    samples[tag].append((time.perf_counter() - t0,
                                         psutil.Process(proc.pid).memory_info().rss))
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
