"""Figure helpers shared by the commands that draw the paper's layouts (matplotlib, Agg)."""
from __future__ import annotations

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
    """Save ``fig`` to ``path`` (its folder made), then close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
