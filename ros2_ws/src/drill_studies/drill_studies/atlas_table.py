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
import heapq
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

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


def write_rows(path: Path, columns: list[str], rows: Iterable[dict[str, Any]]) -> tuple[str, int]:
    """CSV streamed to a temporary file, then renamed: a file is complete or absent, and rows
    that come from a merge are never held together.

    Returns the SHA-256 of what was written and the number of rows.
    """
    digest = hashlib.sha256()
    tmp = path.with_suffix(".tmp")
    count = 0
    with open(tmp, "wb") as f:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")

        def flush() -> None:
            data = buf.getvalue().encode()
            digest.update(data)
            f.write(data)
            buf.seek(0)
            buf.truncate()
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r.get(c)) for c in columns])
            count += 1
            if count % 4096 == 0:
                flush()
        flush()
    os.replace(tmp, path)
    return digest.hexdigest(), count


def chunk_is_sound(cdir: Path, index: int, run_ids: list[int], columns: list[str]) -> bool:
    """The chunk file is there, equals its seal, and holds exactly the runs ``run_ids`` with
    ``columns``."""
    path, seal_path = cdir / f"chunk_{index:05d}.csv", cdir / f"chunk_{index:05d}.seal"
    try:
        seal = json.loads(seal_path.read_text())
        data = path.read_bytes()
        if (hashlib.sha256(data).hexdigest() != seal["sha256"]
                or seal["run_ids"] != run_ids):
            return False
        rows = list(csv.DictReader(io.StringIO(data.decode())))
        return (len(rows) == seal["rows"] == len(run_ids)
                and [int(r["run_id"]) for r in rows] == seal["run_ids"]
                and bool(rows) and list(rows[0]) == columns)
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        return False


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of an atlas CSV (a chunk or ``atlas.csv``), as written (strings)."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _stream(paths: Sequence[Path]) -> Iterator[dict[str, str]]:
    for path in paths:
        with open(path, newline="") as f:
            yield from csv.DictReader(f)


def merged_rows(streams: Sequence[Sequence[Path]]) -> Iterator[dict[str, str]]:
    """The rows of chunk files in run-id order, streamed: each stream is files whose rows follow
    each other in increasing run id; one file of each stream is open at a time."""
    return heapq.merge(*(_stream(paths) for paths in streams), key=lambda r: int(r["run_id"]))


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


class SuccessCounter:
    """Success rates (settled) with Wilson intervals, per controller and per controller and cell,
    counted in one pass over rows as written (a merge's stream: no row is kept).

    A row belongs to the cell whose values it shows as written (``settled_count``'s rule).
    """

    def __init__(self, spec: AtlasSpec) -> None:
        self.keys = spec.grid_keys
        self.cells = {tuple(_fmt(c[k]) for k in self.keys): json.dumps(c, sort_keys=True)
                      for c in spec.cells()}
        #: controller -> [runs, settled, diverged]; (controller, cell) -> the same
        self.totals = {name: [0, 0, 0] for name in spec.controllers}
        self.by_cell = {name: {cell: [0, 0, 0] for cell in self.cells.values()}
                        for name in spec.controllers}

    def count(self, row: dict[str, str]) -> None:
        """Count one row."""
        name = row["controller"]
        if name not in self.totals:
            return
        add = (1, row["settled"] == "true", row["diverged"] == "true")
        cell = self.cells.get(tuple(row[k] for k in self.keys))
        for tally in (self.totals[name], *((self.by_cell[name][cell],) if cell else ())):
            for j, v in enumerate(add):
                tally[j] += v

    def counted(self, rows: Iterable[dict[str, str]]) -> Iterator[dict[str, str]]:
        """The rows, each counted as it passes."""
        for row in rows:
            self.count(row)
            yield row

    def summary(self) -> dict[str, Any]:
        """The rates of the rows counted so far (:func:`summary`'s form)."""
        def rate(n: int, k: int, diverged: int) -> dict[str, Any]:
            return {"runs": n, "settled": k, "rate": k / n if n else math.nan,
                    "wilson95": list(wilson(k, n)), "diverged": diverged}
        return {name: {**rate(*self.totals[name]),
                       "cells": {cell: rate(*t) for cell, t in self.by_cell[name].items()}}
                for name in self.totals}


def summary(spec: AtlasSpec, rows: Iterable[dict[str, str]]) -> dict[str, Any]:
    """Success rates (settled) with Wilson intervals, per controller and per controller and
    cell."""
    counter = SuccessCounter(spec)
    for row in rows:
        counter.count(row)
    return counter.summary()
