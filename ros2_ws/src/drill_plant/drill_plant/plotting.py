"""Figure helpers shared by the commands that draw the paper's layouts (matplotlib, Agg)."""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TABLE_STYLE = dict(color="black", linestyle="--", linewidth=1.0, label="rotary table")
BIT_STYLE = dict(color="red", linestyle="-", linewidth=1.0, label="drill bit")
TORQUE_STYLE = dict(color="blue", linestyle="-", linewidth=1.0, label="control torque")


def speeds_axes(ax, time, table_speed, bit_speed, title=None):
    """Table (black dashed) and bit (red) speed, as in the paper's figures."""
    ax.plot(time, table_speed, **TABLE_STYLE)
    ax.plot(time, bit_speed, **BIT_STYLE)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("angular velocity [rad/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)


def save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


class Progress:
    """A one-line text progress bar on stderr."""

    def __init__(self, label: str, width: int = 40, stream=sys.stderr) -> None:
        self.label, self.width, self.stream, self._last = label, width, stream, -1

    def __call__(self, fraction: float) -> None:
        pct = int(100 * min(max(fraction, 0.0), 1.0))
        if pct == self._last:
            return
        self._last = pct
        filled = self.width * pct // 100
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {pct:3d}%")
        if pct == 100:
            self.stream.write("\n")
        self.stream.flush()
