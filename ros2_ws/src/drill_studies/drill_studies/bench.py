"""One benchmark command: ``ros2 run drill_studies bench [--smoke] [--out docs]`` (``make bench``).

Measures every stage, each next to a baseline measured in the same run, and
writes ``benchmarks.md`` and ``benchmarks.json``. ``--smoke`` runs tiny
versions of every stage (seconds; used by the test suite so this cannot rot).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from drill_plant.progress import Progress

from drill_tools.provenance import git_revision, machine
from drill_plant.tool_main import interruptible, tool_description


from dask.utils import parse_timedelta

from .atlas_dask import CLUSTER_SETTINGS
from .bench_atlas import bench_atlas, bench_atlas_memory
from .bench_graph import (ViewHeardNoStates, bench_lockstep, bench_live,  # noqa: F401
                          bench_memory, bench_realtime, bench_realtime_options, bench_recorder,
                          bench_report, bench_strings)
from .bench_profile import bench_lockstep_profile
from .bench_offline import (bench_fig4, bench_offline, bench_sensing_atlas, spread,  # noqa: F401
                            timed)


TARGETS = [
    ("batched SMC-III closed loop, B = 1000, 200 s, 10 ms [sim s / wall s]",
     lambda r: r["offline"]["batch"]["sim_s_per_wall_s"], ">= 10000", lambda v: v >= 10000),
    ("one SMC-III run, 200 s at 1 kHz [s]",
     lambda r: r["offline"]["1000 Hz smc3"]["ours_s"]["median"], "<= 1 s", lambda v: v <= 1.0),
    ("atlas of 10,000 SMC-III runs, 2 workers, start-up included [s]",
     lambda r: r["atlas"]["wall_s"], "<= 25 s", lambda v: v <= 25.0),
    ("atlas on a running scheduler, 2 worker processes / one core, the same runs [x]",
     lambda r: r["atlas"]["scaling"][1]["ratio_vs_one_core"], ">= 1.8", lambda v: v >= 1.8),
    ("atlas of 1,000,000 runs (interrupted, resumed): rows in atlas.csv",
     lambda r: r["atlas_memory"]["sizes"][-1].get("csv_rows", 0), "1,000,000",
     lambda v: v == 1_000_000),
    ("atlas client peak RSS, 1,000,000 runs / 10,000 runs [x]",
     lambda r: (r["atlas_memory"]["sizes"][-1]["client_peak_rss_mib"]
                / r["atlas_memory"]["sizes"][0]["client_peak_rss_mib"]), "<= 1.25",
     lambda v: v <= 1.25),
    ("default Fig. 4 diagram", lambda r: r["fig4"]["wall_s"], "<= 120 s", lambda v: v <= 120.0),
    ("atlas with the observer in the loop: SMC-III on the surface estimate, a cell's first chunk, "
     "one core [sim s / wall "
     "s]", lambda r: r["sensing_atlas"]["surface"]["first_chunk"], ">= 5000", lambda v: v >= 5000),
    ("lockstep control steps per second", lambda r: r["lockstep"]["lockstep_steps_per_s"],
     ">= 1000", lambda v: v >= 1000),
    ("lockstep / ping-pong (both waiting on a wait set)",
     lambda r: r["lockstep"]["ratio_wait_set"], ">= 0.9", lambda v: v >= 0.9),
    ("1 kHz realtime, quiet, best options: the plant's write period jitter p99 [ms]",
     lambda r: _best_realtime(r)["publication_jitter_ms"]["p99"], "<= 0.5 ms",
     lambda v: v <= 0.5),
    ("1 kHz realtime, quiet, best options: the plant's write period jitter max [ms]",
     lambda r: _best_realtime(r)["publication_jitter_ms"]["max"], "<= 2 ms",
     lambda v: v <= 2.0),
    ("recorder loss at 1 kHz (states)", lambda r: r["recorder"]["lost"], "0", lambda v: v == 0),
    ("lockstep slowdown with `live`, no client", lambda r: r["live"]["cost_idle"], "<= 10 %",
     lambda v: v <= 0.10),
    ("lockstep slowdown with `live`, one client", lambda r: r["live"]["cost_client"], "<= 25 %",
     lambda v: v <= 0.25),
    ("well_a (10 m elements) closed loop at 100 Hz, one core [x real time]",
     lambda r: r["strings"]["well_a_10m_real_time_factor"], ">= 100", lambda v: v >= 100),
    ("plant node on well_a, 100 Hz realtime: publication period jitter p99 [ms]",
     lambda r: r["strings"]["realtime_well_a"]["publication_jitter_ms"]["p99"], "< 2 ms",
     lambda v: v < 2.0),
]


#: figures kept in the history beside the targets: (name, how to get it); "lockstep / ping-pong"
#: is the name the ratio against the executor's ping-pong had when it was the target
HISTORY_EXTRA = [("lockstep / ping-pong", lambda r: r["lockstep"]["ratio"]),
                 ("lockstep / wait-set ping-pong through the plant's content filter",
                  lambda r: r["lockstep"]["ratio_wait_set_filtered"]),
                 ("wait-set ping-pong through the plant's content filter / without it",
                  lambda r: r["lockstep"]["filtered_pingpong_over_bare"])]

#: the figures of the history table: (column, target name); every target is in the JSON
HISTORY_COLUMNS = [("atlas 10k [s]", TARGETS[2][0]), ("2 workers / one core", TARGETS[3][0]),
                   ("lockstep / executor ping-pong", "lockstep / ping-pong"),
                   ("lockstep / wait-set ping-pong", TARGETS[9][0]),
                   ("lockstep / filtered wait-set ping-pong", HISTORY_EXTRA[1][0]),
                   ("1 kHz write jitter p99 [ms]", TARGETS[10][0])]


def _best_realtime(r: dict) -> dict:
    """The quiet 1 kHz realtime run with the lowest p99 write-period jitter."""
    quiet = [x for x in r["realtime_options"] if x["load"] == "quiet"]
    return min(quiet, key=lambda x: x["publication_jitter_ms"]["p99"])


#: the page's prose; its numbers are format fields filled from the results
TEMPLATE = (Path(__file__).resolve().parent / "templates" / "benchmarks.md").read_text()


def _med(stage: dict, key: str) -> str:
    """A stage's median with its min-max."""
    x = stage["spread"][key]
    return f"{x['median']:,.0f} [{x['min']:,.0f}-{x['max']:,.0f}]"


#: the cluster's intervals the atlas section names (health check, system and memory monitor)
INTERVAL_KEYS = ("distributed.admin.tick.interval", "distributed.admin.system-monitor.interval",
                 "distributed.worker.memory.monitor-interval")

def _lockstep_text(ls: dict) -> str:
    """The lockstep paragraph's figures: medians, spreads, both ping-pongs."""
    def rate(key: str) -> str:
        runs = ls["runs"][key]
        return f"{np.median(runs):.0f} [{min(runs):.0f}-{max(runs):.0f}]"
    reps = len(ls["runs"]["lockstep"])
    return (
        f"Lockstep (plant + constant controller, {ls['steps']} steps; {reps} interleaved "
        f"repetitions of each loop, medians, min-max in brackets): "
        f"**{rate('lockstep')} steps/s**; the plant's one command writer is the active "
        "controller, so it reads the commands without its content filter (`command_filter:=auto`, "
        "docs/ros_graph.md). Bare two-process ping-pong with the same messages, "
        "each side waiting on a wait set of its one subscription (the cheapest wait rclpy "
        "offers, `drill_plant.hot_path.HotSubscription`): "
        f"{rate('wait_set')} round trips/s; ratio "
        f"**{ls['ratio_wait_set']:.2f}**"
        + ("" if "ratio_wait_set_per_repetition" not in ls else
           " (each repetition's own ratio, its loops run one after the other: "
           f"{min(ls['ratio_wait_set_per_repetition']):.2f}-"
           f"{max(ls['ratio_wait_set_per_repetition']):.2f})")
        + ". "
        + "The same loop with the plant's content filter on from the start "
        "(`command_filter:=always`: what a lockstep run with a second command writer pays, and "
        f"every realtime run): {rate('lockstep_filtered')} steps/s, "
        f"{ls['filtered_loop_over_loop']:.2f} of the loop without it and "
        f"{ls['ratio_filtered_wait_set']:.2f} of the wait-set ping-pong. The wait-set ping-pong "
        "with the plant's DDS content filter on the ping's command subscription "
        "(`controller = '<name>'`, evaluated by the pong's writer on every command, as the "
        f"controller's writer evaluates it for the plant): {rate('wait_set_filtered')} round "
        f"trips/s, {ls['filtered_pingpong_over_bare']:.2f} of the bare one; the filtered loop / "
        f"it **{ls['ratio_wait_set_filtered']:.2f}**. "
        + _write_cost_text(ls)
        + f"The same ping-pong waiting through rclpy's executor on both sides: "
        f"{rate('executor')} round trips/s (lockstep / it: {ls['ratio']:.2f})."
        + ("" if "lockstep_events" not in ls["runs"] else
           " The same lockstep loop with the controller's other entities (its timer, "
           "services, the run status) on rclpy's EventsExecutor between its waits for states "
           "(`executor:=events`, dispatch in C++; experimental in rclpy, off by "
           f"default): {rate('lockstep_events')} steps/s, ratio to the wait-set ping-pong "
           f"{ls['ratio_wait_set_events']:.2f}. The plant stays on the SingleThreadedExecutor: "
           "its spin on the EventsExecutor fails in rclpy 9.1.2 (`SystemError: null argument to "
           "internal routine`).")
        + _step_split_text(ls))


def _write_cost_text(ls: dict) -> str:
    """What the content filter costs the writer that evaluates it, per command."""
    w = ls.get("command_write_us")
    if not w:
        return ""
    return (
        "A command's publish call, timed in its writer (one reader in another process, "
        f"{w['none']['n']} runs each, medians of their medians): {w['none']['median']:.0f} us "
        f"without a filter, {w['controller']['median']:.0f} us through the plant's filter, "
        f"{w['sequence']['median']:.0f} us through a filter on a number field "
        "(`state_sequence >= 0`): Fast DDS deserializes the whole sample to evaluate a filter, "
        "whatever field it reads (`python -m drill_studies.pingpong reader|writes`). ")


def _live_cpu_text(lv: dict) -> str:
    """What the view and its client used of the two cores while the loop ran."""
    sh = lv.get("cpu_share") or {}
    if "live_client" not in sh:
        return ""
    return (
        " Over the plant's run (its start-up included; medians), the view's process used "
        f"{sh['live_client']:.0%} of a core with the client and {sh['live_idle']:.0%} without "
        f"one, and the benchmark's process, the client's, {sh['bench_client']:.0%} (against "
        f"{sh['bench_without']:.0%} when it only waits for the plant), on the two cores the "
        "loop's two processes run on: a step waits whenever one of them is runnable behind a "
        "spectator.")


def _baseline_texts(at: dict) -> dict[str, str]:
    """The atlas stage's one-core baselines as the doc states them: their range over the run,
    and the two around the 1-worker row (the ones after the LocalCluster row and after the
    1-worker row)."""
    series = at["one_core_runs_per_s_series"]
    around = series[2:4]
    return {"baseline_range": f"{len(series)} measurements, {min(series):.0f}-{max(series):.0f} "
                              "runs/s",
            "one_worker_baselines": " and ".join(f"{v:.0f}" for v in around) + " runs/s"}


def _step_split_text(ls: dict) -> str:
    """The lockstep step split by the plant's own clock (:mod:`drill_plant.step_timing`)."""
    sp = ls.get("step_split_us") or {}
    if not sp:
        return ""
    step = sp["answer_mean"] + sp["own_mean"]
    round_trip = 1e6 / ls["pingpong_wait_set_round_trips_per_s"]
    return (
        " By the plant's own clock (no profiler; each run's figures, medians over the "
        f"repetitions): the answer to a state came {sp['answer_mean']:.0f} us after it on average "
        f"(median {sp['answer_p50']:.0f}, p99 {sp['answer_p99']:.0f}: the state's delivery, the "
        "controller's wake and work, the command's delivery, the plant's own wake), and the "
        f"plant's own work took {sp['own_mean']:.0f} us (median {sp['own_p50']:.0f}, p99 "
        f"{sp['own_p99']:.0f}: the command judged, the period integrated, the state packed and "
        f"written): {step:.0f} us a step, {sp['own_mean'] / step:.0%} of it the plant's. The "
        f"wait-set ping-pong's median round trip is {round_trip:.0f} us.")


def write_doc(r: dict, out: Path, smoke: bool, command: str) -> Path:
    """Write benchmarks.md from the results ``r``: ``templates/benchmarks.md`` with every number
    taken from them; return its path."""
    m, o, sa, st = r["machine"], r["offline"], r["sensing_atlas"], r["strings"]
    stages = (f" Stages {', '.join(m['stages_measured_on_this_date'])} measured on this date "
              f"(`--stages`), the others in the full run of {m['other_stages_from']}."
              if m.get("stages_measured_on_this_date") else "")
    targets = []
    for name, get, target, ok in TARGETS:
        v = get(r)
        verdict = "not judged (smoke sizes)" if smoke else ("yes" if ok(v) else "**no**")
        targets.append(f"| {name} | {v:.4g} | {target} | {verdict} |")
    offline = []
    for key in ("1000 Hz smc3", "100 Hz smc3"):
        x = o[key]
        offline.append(f"| {x['duration_s']:g} s at {key.split(' smc3')[0]} | "
                       f"{x['ours_s']['median']:.3g} "
                       f"[{x['ours_s']['min']:.3g}-{x['ours_s']['max']:.3g}] | "
                       f"{x['python_sampled_s']:.3g} | {x['numpy_path_s']:.3g} | "
                       f"{x['scipy_solve_ivp_s']:.3g} | {x['speedup_vs_python_sampled']:.1f}x | "
                       f"{x['speedup_vs_numpy']:.1f}x | {x['speedup_vs_scipy']:.0f}x |")
    sensing = [f"| full state, compiled batch | {_med(sa, 'full_state')} | 1 | "
               f"{sa['full_state_settled']}/{sa['runs']} |"]
    for mode in ("surface", "mud_pulse", "wired_pipe"):
        mm = sa[mode]
        sensing += [f"| {mode}, first chunk | {_med(sa, mode + ' first')} | "
                    f"{mm['first_chunk'] / sa['full_state']:.2f} | {mm['settled']}/{sa['runs']} |",
                    f"| {mode}, next chunk | {_med(sa, mode + ' next')} | "
                    f"{mm['next_chunk'] / sa['full_state']:.2f} | |"]
    sensing.append("| surface, one run through the sampled loop (the path before) | "
                   f"{sa['run_by_run_surface']:,.0f} | "
                   f"{sa['run_by_run_surface'] / sa['full_state']:.4f} | |")
    realtime = []
    for rt in r["realtime"]:
        j, lat, cpu = rt["period_jitter_ms"], rt["state_to_command_ms"], rt["cpu_percent"]
        realtime.append(f"| {rt['rate_hz']:g} Hz | {rt['achieved_hz']:.1f} Hz | {j['p50']:.3f} / "
                        f"{j['p99']:.3f} / {j['max']:.3f} | {lat['p50']:.3f} / {lat['p99']:.3f} | "
                        f"{cpu['plant']:.0f} % / {cpu['controller']:.0f} % |")
    elements = [f"| {el} | {e['bodies']} | {e['wall_s_per_sim_s'] * 1e3:.2f} | "
                f"{e['real_time_factor']:.0f}x | {e['ratio_vs_liu']:.0f}x slower |"
                for el, e in st["elements"].items()]
    at = r["atlas"]
    scaling = [f"| {x['workers']}{' (oversubscribed: 2 cores)' if x['workers'] > 2 else ''} | "
               f"{x['wall_s']:.1f} | {x['runs_per_s']:.0f} | {x['ratio_vs_one_core']:.2f}x |"
               for x in at["scaling"]]
    pc = at.get("parallel_ceiling")
    ceiling_text = ""
    if pc:
        scaling.append(f"| {pc['processes']} processes without Dask (the baseline in each at "
                       f"once: what the cores give) | {pc['wall_s']:.1f} | "
                       f"{pc['runs_per_s']:.0f} | {pc['ratio_vs_one_core']:.2f}x |")
        share = at["scaling"][1]["runs_per_s"] / pc["runs_per_s"]
        ceiling_text = (f" The 2-worker row reaches {share:.0%} of what {pc['processes']} "
                        "processes give without Dask; " + (
                            "the rest is the scheduler and the client on the same cores, Dask's "
                            "work per task, and the last chunks' imbalance." if share < 1 else
                            "more than all of it: the machine ran faster during the row than "
                            "during the ceiling's measurement, which comes first."))
    two = at["scaling"][1]
    warm_text = (f" (the 2-worker row's warm-up: {two['warm_up_s']:.2f} s, against "
                 f"{at['scaling_chunk_runs'] / two['baseline_runs_per_s']:.2f} s for a chunk "
                 "at the baseline's rate)")
    idle = at.get("idle_cluster_cpu_percent")
    intervals = ", ".join(f"{parse_timedelta(CLUSTER_SETTINGS[k]):g} s" for k in INTERVAL_KEYS)
    if idle:
        ceiling_text += (
            " An idle scheduler with 2 worker processes (their nannies and the `dask worker` "
            f"process included) uses {idle['dask_defaults']:.1f} % of a core at Dask's defaults "
            f"and {idle['quiet']:.1f} % with the atlas's `CLUSTER_SETTINGS`, with which "
            "every row here runs (no profiler; event-loop health check, system monitor and memory "
            f"monitor at {intervals}; measured over {idle['window_s']:g} s each).")
    am = r["atlas_memory"]
    atlas_memory = []
    for x in am["sizes"]:
        how = ""
        if "resumed" in x:
            first = x["first"]
            how = (" (SIGINT at half its chunks: exit 130; then `--resume`)"
                   if first["exit_code"] == 130 else
                   f" (SIGINT sent at half its chunks and not acted on: the atlas ran to the end, "
                   f"exit {first['exit_code']}; `--resume` then found every chunk sound)")
        atlas_memory.append(f"| {x['runs']:,}{how} | {x['wall_s']:.0f} | "
                            f"{x['client_peak_rss_mib']:.0f} | {x['worker_peak_rss_mib']:.0f} | "
                            f"{x.get('csv_rows', 'none'):,} |")
    options = []
    for x in r["realtime_options"]:
        pj, j = x["publication_jitter_ms"], x["period_jitter_ms"]
        options.append(f"| {x['options']} | {x['load']} | {x['achieved_hz']:.1f} Hz | "
                       f"{pj['p50']:.3f} / {pj['p99']:.3f} / {pj['max']:.3f} | "
                       f"{j['p99']:.3f} / {j['max']:.3f} | {x['overrun_states']} | "
                       f"{x['cpu_percent']['plant']:.0f} % |")
    lp = r["lockstep_profile"]
    profile = [f"| {k} | {v:.0f} |" for k, v in lp["per_step_us"].items()]
    ctl = lp.get("controller")
    controller_profile = "" if ctl is None else (
        f"\n| the constant controller's process ({ctl['profiled_s']:.1f} s) | per step [us] |\n"
        "|---|---|\n" + "\n".join(f"| {k} | {v:.0f} |" for k, v in ctl["per_step_us"].items())
        + "\n\nA step of the loop is the plant's work and the controller's one after the other, "
          "and a message each way. Both wait on a wait set of their one subscription and pack "
          "and unpack the two messages themselves (`drill_plant.wire`), as cheaply as the "
          "ping-pong waits and cheaper than it converts. Beyond what the ping-pong does (one "
          "write and one take each side), the plant integrates, judges the command and writes "
          "four more messages a step (the record path's copies of the state and the command, "
          "`/clock` and its copy: after the state, while the controller computes), and the "
          "controller runs its law. No content filter is evaluated: the plant's one command "
          "writer is the active controller (`command_filter:=auto`).\n")
    history = [f"| {h['date']} | {(h.get('git_revision') or '?')[:10]} | "
               f"{', '.join(h['stages'])} | "
               + " | ".join(f"{h['figures'][name]:.4g}" if name in h["figures"] else ""
                            for _, name in HISTORY_COLUMNS) + " |"
               for h in r.get("history", [])[-10:] if not h.get("smoke")]
    mem = r["memory"]
    memory = [f"| {tag} | {mem[tag]['peak_rss_mb']:.1f} | "
              f"{mem[tag]['growth_mb_per_sim_minute']:.3f} |"
              for tag in ("plant", "controller", "recorder") if tag in mem]
    rw = st["realtime_well_a"]
    text = TEMPLATE.format(
        smoke=" (SMOKE RUN: tiny sizes, not representative)" if smoke else "", command=command,
        m=m, stages=stages, target_rows="\n".join(targets), offline_rows="\n".join(offline),
        b=o["batch"], ol=o["open_loop_batch"], r=r, at=at, scaling_rows="\n".join(scaling),
        am=am, atlas_memory_rows="\n".join(atlas_memory), options_rows="\n".join(options),
        history_rows="\n".join(history), lp=lp,
        history_header=" | ".join(c for c, _ in HISTORY_COLUMNS),
        history_rule="|".join("---" for _ in HISTORY_COLUMNS), profile_rows="\n".join(profile),
        controller_profile=controller_profile,
        task_ms=at["scaling"][0]["per_task_overhead_ms"], ceiling_text=ceiling_text,
        warm_text=warm_text, **_baseline_texts(at),
        sa=sa,
        sensing_rows="\n".join(sensing), ls=r["lockstep"],
        lockstep_text=_lockstep_text(r["lockstep"]), rec=r["recorder"], lv=r["live"],
        live_cpu_text=_live_cpu_text(r["live"]),
        ss=r["live"]["steps_per_s"], realtime_rows="\n".join(realtime), st=st,
        liu_ms=st["liu_wall_s"]["median"] * 1e3, element_rows="\n".join(elements), rw=rw,
        pj=rw["publication_jitter_ms"], aj=rw["period_jitter_ms"],
        bag_mib=r["recorder"]["bag_bytes_per_sim_minute_1khz"] / 2**20, rep=r["report"],
        mem=mem, memory_rows="\n".join(memory))
    path = out / ("benchmarks_smoke.md" if smoke else "benchmarks.md")
    path.write_text(text.rstrip("\n") + "\n")
    return path


def _history(json_path: Path, r: dict, stages: list[str], smoke: bool) -> list[dict]:
    """The history of the target figures: the earlier runs' (from the JSON there) and this one's
    (its date, git revision, the stages it measured and every target figure)."""
    def figures(results: dict) -> dict[str, float]:
        out = {}
        for name, get, *_ in [*TARGETS, *HISTORY_EXTRA]:
            try:
                out[name] = float(get(results))
            except (KeyError, IndexError, TypeError, ZeroDivisionError):
                continue  # a stage those results do not have
        return out
    try:
        old = json.loads(json_path.read_text())
    except (OSError, ValueError):
        old = {}
    previous = old.get("history")
    if previous is None and old:  # results from before the history was kept: its first entry
        previous = [{"date": old.get("machine", {}).get("date"), "git_revision": None,
                     "stages": ["not recorded"], "smoke": smoke,
                     "figures": figures(old)}]
    entry = {"date": r["machine"].get("date"), "git_revision": git_revision(),
             "stages": stages, "smoke": smoke, "figures": figures(r)}
    return [*(previous or []), entry]


@interruptible("bench", "its processes are stopped")
def main(argv: list[str] | None = None) -> int:
    """``ros2 run drill_studies bench [--stages ...]`` (``make bench``)."""
    ap = argparse.ArgumentParser(description=tool_description(__doc__))
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--out", default="docs")
    ap.add_argument("--stages", default="", help="comma-separated stages to measure again; the "
                                                  "others are taken from the existing "
                                                  "benchmarks.json (and the doc says so)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="drill_bench_"))
    r: dict = {"machine": machine()}
    steps = [("offline", lambda: bench_offline(args.smoke)),
             ("atlas", lambda: bench_atlas(args.smoke, work)),
             ("sensing_atlas", lambda: bench_sensing_atlas(args.smoke)),
             ("fig4", lambda: bench_fig4(args.smoke, work)),
             ("lockstep", lambda: bench_lockstep(args.smoke, work)),
             ("lockstep_profile", lambda: bench_lockstep_profile(args.smoke, work)),
             ("live", lambda: bench_live(args.smoke, work)),
             ("atlas_memory", lambda: bench_atlas_memory(args.smoke, work)),
             ("realtime", lambda: [bench_realtime(hz, 2.0 if args.smoke else 10.0, work)
                                   for hz in (100.0, 1000.0)]),
             ("realtime_options", lambda: bench_realtime_options(args.smoke, work)),
             ("recorder", lambda: bench_recorder(args.smoke, work)),
             ("report", lambda: bench_report(args.smoke, work)),
             ("memory", lambda: bench_memory(args.smoke, work)),
             ("strings", lambda: bench_strings(args.smoke, work))]
    json_path = out / ("benchmarks_smoke.json" if args.smoke else "benchmarks.json")
    if args.stages:
        chosen = set(args.stages.split(","))
        unknown = sorted(chosen - {n for n, _ in steps})
        if unknown:
            print(f"bench: unknown stage(s) {unknown}; stages: {[n for n, _ in steps]}",
                  file=sys.stderr)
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
    r["history"] = _history(json_path, r, [n for n, _ in steps], args.smoke)
    json_path.write_text(json.dumps(r, indent=1))
    print(write_doc(r, out, args.smoke, command))
    return 0


if __name__ == "__main__":
    sys.exit(main())
