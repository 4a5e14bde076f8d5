"""SIGTERM ends every tool in one line: the processes it started stopped, what it wrote kept."""
import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import yaml

from drill_bringup.processes import find_executable, node_env


def _start(tmp_path, pkg, exe, *args):
    err = open(tmp_path / f"{exe}.err", "w")
    proc = subprocess.Popen([str(find_executable(pkg, exe)), *args], env=node_env(),
                            stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
    return proc, err


def _wait(proc, ready, timeout, what):
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"the tool ended before {what}"
        assert time.monotonic() < deadline, f"no {what} within {timeout} s"
        time.sleep(0.05)


def _terminate(proc, err_path):
    """SIGTERM; the exit code, the stderr lines and the children that outlived it (stopped here by
    PID)."""
    children = psutil.Process(proc.pid).children(recursive=True)
    os.kill(proc.pid, signal.SIGTERM)
    try:
        code = proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    # what it started ends with it: a helper may take a moment to see its parent gone (the
    # multiprocessing resource tracker reads until its pipe closes), never longer than 10 s
    _gone, alive = psutil.wait_procs(children, timeout=10)
    for c in alive:
        try:
            c.kill()
        except psutil.NoSuchProcess:
            pass
    alive = [c.pid for c in alive]
    return code, err_path.read_text().strip().splitlines(), alive, len(children)


def test_sigterm_stops_a_scenario_with_its_nodes_and_keeps_a_sound_bag(tmp_path):
    bag = tmp_path / "run"
    proc, err = _start(tmp_path, "drill_bringup", "scenario", "fig9_smc3", "--bag", str(bag))
    try:
        # the recorder has written states: the run is under way
        _wait(proc, lambda: any(p.stat().st_size > 4096 for p in bag.glob("*.mcap")), 90,
              "bag written")
        code, lines, alive, started = _terminate(proc, Path(err.name))
    finally:
        err.close()
    assert started >= 4, "the runner had not started its nodes"
    assert code == 130 and alive == [], (code, alive, lines)
    assert lines == [
        "scenario: stopped by a signal; its nodes are stopped and the bag so far is closed"], lines
    assert (bag / "metadata.yaml").is_file()
    doctor = subprocess.run([str(Path(sys.executable).parent / "pymcap-cli"), "doctor", str(
        next(bag.glob("*.mcap")))], capture_output=True, text=True, timeout=120)
    assert doctor.returncode == 0 and "passed MCAP doctor checks" in " ".join(
        doctor.stdout.split()), doctor.stdout


def test_sigterm_stops_an_atlas_with_its_workers_and_resume_finishes_it(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({"name": "sig", "base": "fig9_smc3",
                                    "controllers": ["smc3", "stiff_pi"],
                                    "grid": {"target_speed": [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]},
                                    "uncertainty": {"samples": 4, "seed": 1,
                                                    "bounds_scale": 1.0}}))
    out = tmp_path / "atlas"
    proc, err = _start(tmp_path, "drill_studies", "atlas", str(spec), "--out", str(out),
                       "--workers", "2", "--chunk-size", "2", "--no-figures")
    try:
        _wait(proc, lambda: len(list((out / "chunks").glob("chunk_*.csv"))) >= 1, 120,
              "chunk written")
        code, lines, alive, started = _terminate(proc, Path(err.name))
    finally:
        err.close()
    assert started >= 2, "the atlas had not started its workers"
    assert code == 130 and alive == [], (code, alive, lines)
    assert (lines[-1] == "atlas: stopped by a signal; the chunks written so far stay; --resume "
                         "finishes the atlas")
    assert not any("Traceback" in line for line in lines), lines
    done = subprocess.run([str(find_executable("drill_studies", "atlas")), str(spec), "--out", str(
        out), "--workers", "2", "--chunk-size", "2", "--no-figures", "--resume"],
                          env=node_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = list(csv.DictReader(open(out / "atlas.csv")))
    assert sorted(int(r["run_id"]) for r in rows) == list(range(48))
