"""The atlas's table: one CSV row per run, written in sealed chunk files and read back, and the
success rates of its rows (the settled share with its 95 % Wilson interval, per controller and
per cell).

Values are written as :func:`_fmt` gives them (``repr`` of floats, ``true``/``false``, empty for
None), so that a row read back compares equal to the row written and ``settled_count`` selects by
the written form.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .atlas_spec import AtlasSpec


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def write_rows(path: Path, columns: list[str], rows: Iterable[dict[str, Any]]) -> str:
    """CSV written whole to a temporary file, then renamed: a chunk file is complete or absent.

    Returns the SHA-256 of what was written.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_fmt(r.get(c)) for c in columns])
    data = buf.getvalue().encode()
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return hashlib.sha256(data).hexdigest()


def chunk_is_sound(cdir: Path, index: int, runs: list[dict[str, Any]], columns: list[str]) -> bool:
    """The chunk file is there, equals its seal, and holds exactly ``runs`` with ``columns``."""
    path, seal_path = cdir / f"chunk_{index:05d}.csv", cdir / f"chunk_{index:05d}.seal"
    try:
        seal = json.loads(seal_path.read_text())
        data = path.read_bytes()
        if (hashlib.sha256(data).hexdigest() != seal["sha256"]
                or seal["run_ids"] != [r["run_id"] for r in runs]):
            return False
        rows = list(csv.DictReader(io.StringIO(data.decode())))
        return (len(rows) == seal["rows"] == len(runs)
                and [int(r["run_id"]) for r in rows] == seal["run_ids"]
                and bool(rows) and list(rows[0]) == columns)
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        return False


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of an atlas CSV (a chunk or ``atlas.csv``), as written (strings)."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a rate."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def settled_count(rows: list[dict[str, str]], **where: Any) -> tuple[int, int]:
    """(settled, runs) among the CSV rows whose columns equal ``where`` (values as written in the
    CSV)."""
    sel = [r for r in rows if all(r[k] == _fmt(v) for k, v in where.items())]
    return sum(r["settled"] == "true" for r in sel), len(sel)


def summary(spec: AtlasSpec, rows: list[dict[str, str]]) -> dict[str, Any]:
    """Success rates (settled) with Wilson intervals, per controller and per controller and
    cell."""
    out: dict[str, Any] = {}
    for name in spec.controllers:
        mine = [r for r in rows if r["controller"] == name]
        ok, n = settled_count(mine)
        cells = {}
        for cell in spec.cells():
            k, nc = settled_count(mine, **cell)
            cells[json.dumps(cell, sort_keys=True)] = {
                "runs": nc, "settled": k, "rate": k / nc if nc else math.nan,
                "wilson95": list(wilson(k, nc)),
                "diverged": settled_count([r for r in mine if r["diverged"] == "true"], **cell)[1]}
        out[name] = {"runs": n, "settled": ok, "rate": ok / n if n else math.nan,
                     "wilson95": list(wilson(ok, n)),
                     "diverged": sum(r["diverged"] == "true" for r in mine), "cells": cells}
    return out
