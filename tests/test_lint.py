"""Lint in the suite: ruff (pinned in requirements.txt, configured in ruff.toml) over every package
and test."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATHS = ([f"ros2_ws/src/{pkg}"
          for pkg in ("drill_plant", "drill_controller", "drill_tools", "drill_bringup",
                      "drill_studies")] + ["tests", "scripts", "examples"])


def test_ruff_finds_nothing():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", *PATHS], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
