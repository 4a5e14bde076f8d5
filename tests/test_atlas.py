"""The robustness atlas as a user runs it: on a Dask LocalCluster, resumable, reproducible."""
import csv
import json
import os
import subprocess
import sys

import cloudpickle
import pytest
import yaml

from drill_studies.atlas import run_atlas
from drill_studies.atlas_dask import start_scheduler_and_workers
from drill_studies.atlas_spec import AtlasSpecError, parse_spec
from drill_bringup.processes import find_executable, node_env
from drill_bringup.scenario import load_scenario, run_offline

# the helpers below run on Dask workers, which cannot import this file
cloudpickle.register_pickle_by_value(sys.modules[__name__])

TINY = {"name": "tiny", "base": "fig9_smc3", "controllers": ["smc3", "stiff_pi"],
        "grid": {"preset": ["liu", "liu_n4"], "target_speed": [3.0, 4.0]},
        "uncertainty": {"samples": 2, "seed": 3, "bounds_scale": 1.0}}


def _csv(path):
    return (path / "atlas.csv").read_text()


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory):
    out = tmp_path_factory.mktemp("atlas2")
    summary = run_atlas(parse_spec(TINY), out, workers=2, chunk_size=3, progress=False)
    return out, summary


def test_two_workers_give_every_run_and_a_summary(two_workers):
    out, summary = two_workers
    rows = list(csv.DictReader(open(out / "atlas.csv")))
    assert [int(r["run_id"]) for r in rows] == list(range(16))
    assert {r["controller"] for r in rows} == {"smc3", "stiff_pi"}
    assert all(r["diverged"] in ("true", "false") and r["settled"] in ("true", "false")
               for r in rows)
    s = json.loads((out / "atlas.json").read_text())
    assert s["runs"] == 16 and s["git_revision"] and set(s["controllers"]) == {"smc3", "stiff_pi"}
    lo, hi = s["controllers"]["smc3"]["wilson95"]
    assert 0.0 <= lo <= s["controllers"]["smc3"]["rate"] <= hi <= 1.0


def test_one_worker_gives_the_identical_atlas(two_workers, tmp_path):
    out2, _ = two_workers
    run_atlas(parse_spec(TINY), tmp_path, workers=1, chunk_size=3, progress=False)
    assert _csv(tmp_path) == _csv(out2)


def test_a_resumed_atlas_equals_an_uninterrupted_one(two_workers, tmp_path):
    out2, _ = two_workers
    spec = parse_spec(TINY)
    assert run_atlas(spec, tmp_path, workers=2, chunk_size=3, progress=False, stop_after=2) == {}
    assert not (tmp_path / "atlas.csv").exists()
    partial = sorted(p.name for p in (tmp_path / "chunks").glob("chunk_*.csv"))
    assert 2 <= len(partial) < 6
    with pytest.raises(AtlasSpecError, match="chunk size"):  # not the chunks it was started with
        run_atlas(spec, tmp_path, workers=2, chunk_size=4, progress=False, resume=True)
    # without a chunk size, a resume takes the atlas's own
    summary = run_atlas(spec, tmp_path, workers=2, progress=False, resume=True)
    assert summary["chunk_size"] == 3 and _csv(tmp_path) == _csv(out2)


def test_the_nominal_fig9_point_settles_as_in_the_paper_reproduction(tmp_path):
    summary = run_atlas(parse_spec({"name": "nominal", "base": "fig9_smc3",
                                    "controllers": ["smc3"]}), tmp_path, workers=1, progress=False)
    row = next(csv.DictReader(open(tmp_path / "atlas.csv")))
    off = run_offline(load_scenario("fig9_smc3")).metrics()
    assert row["settled"] == "true" and summary["controllers"]["smc3"]["settled"] == 1
    assert float(row["settling_time"]) == pytest.approx(off["settling_time"], abs=1e-9)


def test_the_command_refuses_a_bad_spec_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**TINY, "grid": {"target_speed": [3.0], "warp": [1.0]}}))
    out = tmp_path / "never"
    p = subprocess.run([str(find_executable("drill_studies", "atlas")), str(bad), "--out",
                        str(out)], capture_output=True, text=True, env=node_env(), timeout=120)
    assert (p.returncode == 2 and "grid.warp: unknown key" in p.stderr
            and len(p.stderr.strip().splitlines()) == 1)
    assert not out.exists()
    broken = tmp_path / "broken.yaml"
    broken.write_text("grid: [unclosed")
    p = subprocess.run([str(find_executable("drill_studies", "atlas")), str(broken), "--out",
                        str(out)], capture_output=True, text=True, env=node_env(), timeout=120)
    assert p.returncode == 2 and "broken YAML" in p.stderr and not out.exists()


def test_the_same_atlas_on_a_running_scheduler(two_workers, tmp_path, monkeypatch):
    """`--scheduler`: a `dask scheduler` and a `dask worker` started as processes (loopback
    only); called, as from a notebook, inside the user's own client of that scheduler, the atlas
    waits on its own client's futures (on the user's, each result would wait for the timeout),
    and holds at most 4 chunks per worker thread in flight (here at least 2: fewer than its 6)."""
    import distributed
    from drill_bringup import processes
    from drill_studies import atlas, atlas_dask
    out2, _ = two_workers
    waits, in_flight = [], []
    real_wait, real_completed = distributed.wait, atlas.completed

    def wait(fs, *args, **kwargs):
        waits.append({f.client for f in fs} == {distributed.default_client()})
        return real_wait(fs, *args, **kwargs)

    def completed(client, futures, scheduler):
        for fut in real_completed(client, futures, scheduler):
            in_flight.append(len(futures))
            yield fut
    monkeypatch.setattr(distributed, "wait", wait)
    monkeypatch.setattr(atlas, "completed", completed)
    monkeypatch.setattr(atlas_dask, "MIN_IN_FLIGHT", 2)
    with processes.Group(tmp_path / "logs") as g:
        addr = start_scheduler_and_workers(g)
        with distributed.Client(addr, timeout=30) as user:
            run_atlas(parse_spec(TINY), tmp_path / "out", scheduler=addr, chunk_size=3,
                      progress=False)
            settings = [user.run_on_scheduler(_intervals), *user.run(_intervals).values()]
        listening = _listening_beyond_loopback({p.pid for p in g.procs.values()})
    assert settings == QUIET, settings
    assert _csv(tmp_path / "out") == _csv(out2)
    assert waits and all(waits), f"waits through the atlas's own client: {waits}"
    assert max(in_flight) == 4, f"chunks in flight as each finished: {in_flight}"
    assert not listening, f"Dask processes listening beyond loopback: {listening}"


def _intervals(dask_worker=None, dask_scheduler=None):
    """What a running Dask scheduler or worker does periodically: its event-loop health check and
    system monitor [ms], its memory monitor [s] (a worker), whether it profiles; a worker's
    allocator settings."""
    server = dask_scheduler or dask_worker
    calls = server.periodic_callbacks
    out = {"tick": calls["tick"].callback_time, "monitor": calls["monitor"].callback_time,
           "profile": "profile" in calls,
           # the developer logs' length (the transition log, kept by each)
           "log": (server.state.log if hasattr(server, "state")
                   else server.transition_log).maxlen}
    if hasattr(server, "memory_manager"):  # a worker
        out["memory"] = server.memory_manager.memory_monitor_interval
        out["allocator"] = {k: os.environ.get(k) for k in ("MALLOC_TRIM_THRESHOLD_",
                                                          "MALLOC_MMAP_THRESHOLD_")}
    return out


#: :func:`_intervals` of a scheduler and a worker with the atlas's CLUSTER_SETTINGS
QUIET = [{"tick": 1000.0, "monitor": 2000.0, "profile": False, "log": 100},
         {"tick": 1000.0, "monitor": 2000.0, "profile": False, "log": 100, "memory": 1.0,
          "allocator": {"MALLOC_TRIM_THRESHOLD_": "134217728",
                        "MALLOC_MMAP_THRESHOLD_": "33554432"}}]


def test_the_local_clusters_scheduler_and_workers_run_quiet():
    """The embedded LocalCluster's scheduler and workers have the atlas's Dask settings (no
    profiler, slow health checks and monitors)."""
    from drill_studies.atlas_dask import client_of
    client, cluster = client_of(1, None)
    try:
        settings = [client.run_on_scheduler(_intervals), *client.run(_intervals).values()]
        client_log = client.scheduler_comm.recent_message_log.maxlen
    finally:
        client.close()
        cluster.close()
    assert settings == QUIET, settings
    assert client_log == 100  # the client's stream to the scheduler keeps as few messages


def _listening_beyond_loopback(pids):
    """Listening TCP sockets of these processes (and their children) not on 127.0.0.1 (from
    /proc)."""
    import os
    children = set(pids)
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                ppid = int(open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
            if ppid in pids:
                children.add(int(d))
    inodes = set()
    for pid in children:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    bad = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in open(table).read().splitlines()[1:]:
            f = line.split()
            local, state, inode = f[1], f[3], f[9]
            loopback = ("0100007F:", "00000000000000000000000001000000:")
            if state == "0A" and inode in inodes and not local.startswith(loopback):
                bad.append(local)
    return bad


def _atlas_cli(*args, timeout=120):
    return subprocess.run([str(find_executable("drill_studies", "atlas")), *args],
                          capture_output=True, text=True, env=node_env(), timeout=timeout)


def test_a_resume_recomputes_every_chunk_that_is_not_what_it_was_sealed_as(two_workers, tmp_path):
    out2, _ = two_workers
    spec = parse_spec(TINY)
    assert run_atlas(spec, tmp_path, workers=1, chunk_size=3, progress=False, stop_after=5) == {}
    chunks = sorted((tmp_path / "chunks").glob("chunk_*.csv"))
    assert len(chunks) == 5
    text = [c.read_text() for c in chunks]
    chunks[0].write_text(text[0][: len(text[0]) // 2])          # cut mid-line
    chunks[1].write_text(text[1].splitlines()[0] + "\n")         # header only
    chunks[2].write_text(text[3])                                # another chunk copied over it
    chunks[3].write_text("")                                     # empty
    # a broken seal
    (tmp_path / "chunks" / chunks[4].name.replace(".csv", ".seal")).write_text("garbage")
    run_atlas(spec, tmp_path, workers=1, chunk_size=3, progress=False, resume=True)
    assert _csv(tmp_path) == _csv(
        out2), "a resumed atlas over damaged chunks differs from an uninterrupted one"


def test_a_resume_over_a_changed_base_or_a_corrupt_marker_is_refused_in_one_line(tmp_path):
    out = tmp_path / "out"
    spec = {**TINY, "grid": {"target_speed": [4.0]}, "uncertainty": {"samples": 1}}
    assert run_atlas(parse_spec(spec), out, workers=1, chunk_size=3, progress=False,
                     stop_after=1) == {}
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump({**spec, "base": "fig11_smc3"}))
    p = _atlas_cli(str(changed), "--out", str(out), "--resume", "--no-figures")
    assert (p.returncode == 2 and p.stderr.count("\n") == 1
            and "another spec, base scenario" in p.stderr), p.stderr
    (out / "atlas_spec.json").write_text("{not json")
    p = _atlas_cli(str(changed), "--out", str(out), "--resume", "--no-figures")
    assert (p.returncode == 2 and p.stderr.count("\n") == 1
            and "not an atlas marker" in p.stderr), p.stderr


def test_an_unreachable_scheduler_and_bad_option_combinations_are_one_line_exit_2(tmp_path):
    p = _atlas_cli("nominal", "--out", str(tmp_path / "a"), "--scheduler", "tcp://127.0.0.1:9",
                   "--scheduler-timeout", "1")
    assert (p.returncode == 2 and p.stderr.count("\n") == 1
            and "cannot reach the Dask scheduler" in p.stderr), p.stderr[-800:]
    p = _atlas_cli("nominal", "--out", str(tmp_path / "b"), "--samples", "5")
    assert p.returncode == 2 and "--samples needs an uncertainty: section" in p.stderr, p.stderr
    p = _atlas_cli("nominal", "--out", str(tmp_path / "c"), "--workers", "2", "--scheduler",
                   "tcp://127.0.0.1:9")
    assert p.returncode == 2 and "--workers sizes the local cluster" in p.stderr, p.stderr
    assert not any((tmp_path / d).exists() for d in "abc")


def test_a_task_carries_everything_a_worker_needs(tmp_path):
    """A worker that cannot read the client's files (they are gone) runs the atlas of a spec whose
    base scenario and preset are files of the client's."""
    import shutil

    from drill_bringup import processes
    from drill_studies.atlas_spec import load_spec
    from drill_plant.parameters import PRESET_DIR
    client_files = tmp_path / "client"
    client_files.mkdir()
    shutil.copy(PRESET_DIR / "liu.yaml", client_files / "my_string.yaml")
    base = yaml.safe_load(open(find_scenario("fig9_smc3")))
    base["plant"]["preset"] = str(client_files / "my_string.yaml")
    (client_files / "base.yaml").write_text(yaml.safe_dump(base))
    (client_files / "spec.yaml").write_text(yaml.safe_dump({"name": "far", "base": "base.yaml",
                                                            "controllers": ["smc3"],
                                                            "grid": {"target_speed": [3.0, 4.0]}}))
    cwd = os.getcwd()
    os.chdir(client_files)  # the spec names its base relative to where the client runs
    try:
        spec = load_spec("spec.yaml")
    finally:
        os.chdir(cwd)
    shutil.rmtree(client_files)
    with processes.Group(tmp_path / "logs") as g:
        addr = start_scheduler_and_workers(g)
        summary = run_atlas(spec, tmp_path / "out", scheduler=addr, chunk_size=1, progress=False)
    assert summary["runs"] == 2
    local = run_atlas(spec, tmp_path / "local", workers=1, chunk_size=1, progress=False)
    assert local["runs"] == 2 and _csv(tmp_path / "out") == _csv(tmp_path / "local")


def find_scenario(name):
    from drill_bringup.scenario import SCENARIO_DIR
    return SCENARIO_DIR / f"{name}.yaml"


def test_a_scheduler_killed_mid_run_is_one_line_and_the_atlas_resumes(two_workers, tmp_path):
    import signal
    import time
    from drill_bringup import processes
    out2, _ = two_workers
    spec = tmp_path / "tiny.yaml"
    spec.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "out"
    with processes.Group(tmp_path / "logs") as g:
        addr = start_scheduler_and_workers(g)
        atlas = subprocess.Popen([str(find_executable("drill_studies", "atlas")), str(
            spec), "--out", str(out), "--scheduler", addr, "--chunk-size", "1", "--no-figures"],
                                 env=node_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)
        try:
            deadline = time.monotonic() + 120
            while not list((out / "chunks").glob("*.seal")):  # the first chunk is written
                assert atlas.poll() is None and time.monotonic() < deadline, atlas.communicate()
                time.sleep(0.05)
            g.procs["scheduler"].send_signal(signal.SIGKILL)
            _, err = atlas.communicate(timeout=120)
        finally:
            processes.stop(atlas)
    assert atlas.returncode == 1, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "--resume finishes the atlas" in err
    assert not (out / "atlas.csv").exists()
    again = _atlas_cli(str(spec), "--out", str(out), "--resume", "--workers", "1", "--chunk-size",
                       "1", "--no-figures", timeout=300)
    assert again.returncode == 0, again.stderr
    assert _csv(out) == _csv(out2)
