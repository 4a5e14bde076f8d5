"""Reading the project's YAML files (presets, strings, scenarios, gains, atlas specs) with clear
errors.

Every file is read by one loader, so a number means the same in every file: ``1e6`` and
``79.3e9`` are floats (YAML 1.2 reads them so, PyYAML's YAML 1.1 would read strings), and a
document may expand through its aliases (``*name``) to at most ``MAX_YAML_NODES`` values (an
alias bomb is refused before anything walks it).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

#: largest YAML file read [bytes]: our files are a few kB
MAX_YAML_BYTES = 1 << 20


#: most values a YAML document may expand to, aliases counted at every use (our files: < 1,000)
MAX_YAML_NODES = 100_000


class _Loader(yaml.SafeLoader):
    """A safe loader with YAML 1.2 floats and a bound on what aliases expand to."""

    def compose_document(self):  # noqa: D102 - PyYAML's hook
        node = super().compose_document()
        size = _expanded_size(node, {})
        if size > MAX_YAML_NODES:
            raise yaml.composer.ComposerError(None, None, f"the document expands to {size} values "
                                              "through its aliases; at most "
                                              f"{MAX_YAML_NODES}", node.start_mark)
        return node


def _expanded_size(node, seen: dict) -> int:
    """Values of ``node`` with every alias expanded (memoised on the shared nodes)."""
    if id(node) in seen:
        return seen[id(node)]
    seen[id(node)] = 1  # a recursive alias counts once more, not forever
    if isinstance(node, yaml.SequenceNode):
        size = 1 + sum(_expanded_size(child, seen) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        size = 1 + sum(_expanded_size(k, seen) + _expanded_size(v, seen) for k, v in node.value)
    else:
        size = 1
    seen[id(node)] = size
    return size


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def load_yaml_text(text: str) -> Any:
    """Parse YAML text with the project's loader (yaml.YAMLError on bad input)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader


def available(folder: Path) -> list[str]:
    """Names of the YAML files shipped in ``folder``."""
    return sorted(f.stem for f in Path(folder).glob("*.yaml"))


def read_yaml(source: str | Path, kind: str, error: type[Exception],
              folder: Path | None = None) -> tuple[Any, Path]:
    """Load a YAML file given by path, or by name from ``folder`` (a source without suffix).

    Raises ``error`` for an unknown name, an unreadable, oversized or non-UTF-8 file, broken
    YAML or an alias bomb.
    """
    path = Path(source)
    if folder is not None and not path.suffix:
        path = Path(folder) / f"{source}.yaml"
        if not path.exists():
            raise error(f"unknown {kind} {str(source)!r}; available: {available(folder)}")
    try:
        if path.stat().st_size > MAX_YAML_BYTES:
            raise error(f"{kind} file {path} is larger than {MAX_YAML_BYTES} bytes")
        return load_yaml_text(path.read_text(encoding="utf-8")), path
    except OSError as exc:
        raise error(f"cannot read {kind} file {path}: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise error(
            f"{kind} file {path} is not UTF-8 text: {exc.reason} at byte {exc.start}") from exc
    except yaml.YAMLError as exc:
        raise error(f"broken YAML in {path}{_where(exc)}: {_problem(exc)}") from exc


def _where(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    return f", line {mark.line + 1} column {mark.column + 1}" if mark is not None else ""


def _problem(exc: yaml.YAMLError) -> str:
    """The parser's reason on one line (its own text quotes the offending lines)."""
    parts = [getattr(exc, "context", None), getattr(exc, "problem", None)]
    text = "; ".join(p for p in parts if p) or str(exc)
    return " ".join(text.split())
