"""Reading the project's YAML files (presets, scenarios, gains) with clear errors."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


def available(folder: Path) -> list[str]:
    """Names of the YAML files shipped in ``folder``."""
    return sorted(f.stem for f in Path(folder).glob("*.yaml"))


def read_yaml(source: str | Path, kind: str, error: type[Exception],
              folder: Path | None = None) -> tuple[Any, Path]:
    """Load a YAML file given by path, or by name from ``folder`` (a source without suffix).

    Raises ``error`` for an unknown name, an unreadable file or broken YAML.
    """
    path = Path(source)
    if folder is not None and not path.suffix:
        path = Path(folder) / f"{source}.yaml"
        if not path.exists():
            raise error(f"unknown {kind} {str(source)!r}; available: {available(folder)}")
    try:
        return yaml.safe_load(path.read_text()), path
    except OSError as exc:
        raise error(f"cannot read {kind} file {path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise error(f"broken YAML in {path}: {exc}") from exc
