"""Start and stop the project's ROS 2 executables as processes (no ``ros2 launch`` here).

Executables are resolved through the ament index (``ament_index_python``) exactly as
``ros2 run`` does: the package's prefix holds ``lib/<package>/<executable>``.
Every process started here is stopped by PID.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, Mapping, Sequence

#: variables every process of this project must have (DDS traffic stays on loopback)
DDS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


class ExecutableNotFound(LookupError):
    """The package or its executable is not in any prefix of AMENT_PREFIX_PATH."""


def find_executable(package: str, executable: str) -> Path:
    """Path of ``executable`` of ``package``, looked up like ``ros2 run``."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise ExecutableNotFound(f"package {package!r} not found in the ament index "
                                 "(AMENT_PREFIX_PATH)") from None
    exe = prefix / "lib" / package / executable
    if exe.is_file() and os.access(exe, os.X_OK):
        return exe
    available = sorted(p.name for p in (prefix / "lib" / package).glob("*") if p.is_file())
    raise ExecutableNotFound(
        f"package {package!r} has no executable {executable!r} (has: {available})")


def node_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for a node process: ours, plus the DDS settings, plus ``extra``."""
    env = dict(os.environ)
    env.update(DDS_ENV)
    env.setdefault("PYTHONUNBUFFERED", "1")
    if extra:
        env.update(extra)
    return env


def start(package: str, executable: str, args: Sequence[str] = (),
          env: Mapping[str, str] | None = None, log: IO | None = None) -> subprocess.Popen:
    """Start ``ros2 run package executable args...`` as a child process."""
    exe = find_executable(package, executable)
    return subprocess.Popen([str(exe), *args], env=node_env(env),
                            stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)


def start_module(module: str, args: Sequence[str] = (), env: Mapping[str, str] | None = None,
                 log: IO | None = None) -> subprocess.Popen:
    """Start ``python -m module args...`` (helpers that are not ROS executables)."""
    return start_command([sys.executable, "-m", module, *args], env=env, log=log)


def start_command(argv: Sequence[str], env: Mapping[str, str] | None = None,
                  log: IO | None = None) -> subprocess.Popen:
    """Start any command (a user's node, in any language) with the project's environment."""
    return subprocess.Popen(list(argv), env=node_env(env), stdout=log or subprocess.DEVNULL,
                            stderr=subprocess.STDOUT, start_new_session=True)


def stop(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """Stop a child by PID: SIGINT, then SIGTERM, then SIGKILL; return its exit code."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        if proc.poll() is not None:
            break
        try:
            os.kill(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()


def stop_all(procs: Sequence[subprocess.Popen], timeout: float = 5.0) -> None:
    """Stop several children (SIGINT to all first, so they shut down in parallel)."""
    for p in procs:
        if p.poll() is None:
            try:
                os.kill(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + timeout
    for p in procs:
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
        stop(p, timeout=0.5)


class Group:
    """The processes of one run, each logging to ``log_dir/<tag>.log``; all stopped by PID on exit.

    ``with Group(log_dir) as g: g.start("plant", "drill_plant", "plant", "--ros-args", ...)``
    """

    def __init__(self, log_dir: str | Path) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs: list[IO] = []

    def _log(self, tag: str) -> IO:
        log = open(self.log_dir / f"{tag}.log", "w")
        self._logs.append(log)
        return log

    def start(self, tag: str, package: str, executable: str, *args: str,
              env: Mapping[str, str] | None = None) -> subprocess.Popen:
        """``ros2 run package executable args...`` as ``tag``."""
        self.procs[tag] = start(package, executable, list(args), env=env, log=self._log(tag))
        return self.procs[tag]

    def start_module(self, tag: str, module: str, *args: str,
                     env: Mapping[str, str] | None = None) -> subprocess.Popen:
        """``python -m module args...`` as ``tag``."""
        self.procs[tag] = start_module(module, list(args), env=env, log=self._log(tag))
        return self.procs[tag]

    def start_command(self, tag: str, argv: Sequence[str],
                      env: Mapping[str, str] | None = None) -> subprocess.Popen:
        """Any command as ``tag`` (a user's node)."""
        self.procs[tag] = start_command(argv, env=env, log=self._log(tag))
        return self.procs[tag]

    def log(self, tag: str) -> str:
        """The log of process ``tag`` so far (stdout and stderr)."""
        for f in self._logs:
            f.flush()
        return (self.log_dir / f"{tag}.log").read_text()

    def close(self) -> None:
        """Stop every process (last started first, by PID) and close the logs."""
        stop_all(list(self.procs.values())[::-1])
        for log in self._logs:
            log.close()

    def __enter__(self) -> "Group":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def remove_stale_shared_memory(shm: Path = Path("/dev/shm")) -> list[str]:
    """Remove Fast DDS shared-memory files no live process maps; return their names.

    A participant maps its ports and segments while it lives, so an unmapped ``fastdds_*`` file
    was left by a process that died. Most such files are harmless, but a node killed (SIGKILL)
    while it set a port up leaves it half-initialised, and every later participant of this machine
    that is given that port number spins forever inside Fast DDS (seen here: a pytest process and a
    controller stuck in ``Node()``; eProsima/Fast-DDS#1144). ``fastdds shm clean`` skips a port
    without its lock file, which is exactly that case.
    """
    mapped: set[str] = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            for line in maps.read_text().splitlines():
                if str(shm) in line:
                    mapped.add(line.rsplit("/", 1)[-1])
        except OSError:
            continue  # the process ended meanwhile, or is not ours to read
    removed = []
    try:
        names = [p.name for p in shm.iterdir()]
    except OSError:
        return removed
    for name in names:
        base = name[len("sem."):] if name.startswith("sem.") else name
        if not base.startswith("fastdds_"):
            continue
        owner = base.removesuffix("_el").removesuffix("_mutex")
        if owner in mapped:
            continue
        try:
            (shm / name).unlink()
            removed.append(name)
        except OSError:
            pass
    return removed
