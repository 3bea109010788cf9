"""Load a scenario YAML file into a validated ``Scenario`` (YAML parsing lives outside the core)."""

from __future__ import annotations

from pathlib import Path

import yaml

from social_foraging.core.scenario import Scenario, validate_scenario
from social_foraging.errors import InputError


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    A missing or unreadable file, malformed YAML, and every validation problem raise
    ``InputError`` naming the file (and the field).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(path), "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), "", f"cannot read file: {exc}") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise InputError(str(path), "", f"bad YAML{where}: {problem}") from None
    if raw is None:
        raise InputError(str(path), "", "file is empty")
    return validate_scenario(raw, str(path))


def load_scenario_parameter(path: str) -> Scenario:
    """A node's ``scenario_file`` parameter, loaded and validated (InputError naming file and field)."""
    if not path:
        raise InputError("parameters", "scenario_file", "not set")
    return load_scenario(path)
