"""Where a result comes from: the machine, the package versions, the git revision."""
from __future__ import annotations

import os
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path


def machine() -> dict:
    """CPU, cores, Python, kernel, versions of the packages that matter, date, host."""
    try:
        cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                    if ln.startswith("model name")), platform.processor())
    except OSError:
        cpu = platform.processor()
    versions = {}
    for dist in ("ros-rclpy", "ros-rmw-fastrtps-cpp", "ros-fastdds", "numpy", "scipy", "mcap"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = "?"
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "kernel": platform.release(), "versions": versions,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "host": platform.node()}


def git_revision() -> str:
    """HEAD of the checkout this code runs from ("unknown" outside a git checkout)."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True, cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
