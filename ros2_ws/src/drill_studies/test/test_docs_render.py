"""The committed pages that can be rendered from committed data are what their generators make of
it: docs/benchmarks.md from docs/benchmarks.json, docs/reliability.md from docs/reliability.json.

An edit of a generator or of its template that changes the page fails here until the page is
written again (``ros2 run drill_studies bench --stages ...``, ``reliability --render``).
"""
import json
from pathlib import Path

from drill_studies.bench import write_doc as bench_doc
from drill_studies.reliability import write_doc as reliability_doc
from drill_studies.reliability_rig import Outcome

DOCS = Path(__file__).resolve().parents[4] / "docs"


def test_the_benchmarks_page_is_its_generators_rendering_of_benchmarks_json(tmp_path):
    results = json.loads((DOCS / "benchmarks.json").read_text())
    page = bench_doc(results, tmp_path, False, "ros2 run drill_studies bench (make bench)")
    assert page.read_text() == (DOCS / "benchmarks.md").read_text()


def test_the_reliability_page_is_its_generators_rendering_of_reliability_json(tmp_path):
    data = json.loads((DOCS / "reliability.json").read_text())
    results = {k: [Outcome(**d) for d in v] for k, v in data["results"].items()}
    command = data.get("command", "ros2 run drill_studies reliability")
    page = reliability_doc(results, tmp_path, command, data["machine"], data.get("hostile"))
    assert page.read_text() == (DOCS / "reliability.md").read_text()
