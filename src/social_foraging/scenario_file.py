"""Load a scenario YAML file into a validated ``Scenario`` (YAML parsing lives outside the core)."""

from __future__ import annotations

import functools
from pathlib import Path

import yaml

from social_foraging.core.scenario import Scenario, validate_scenario
from social_foraging.errors import InputError


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    A missing or unreadable file, malformed YAML, and every validation problem raise
    ``InputError`` naming the file (and the field).
    """
    return _scenario_from_text(_read_text(Path(path)), str(path))


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(path), "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), "", f"cannot read file: {exc}") from None


def _scenario_from_text(text: str, path: str) -> Scenario:
    """The validated scenario of a file's text (``path`` names it in errors)."""
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise InputError(path, "", f"bad YAML{where}: {problem}") from None
    if raw is None:
        raise InputError(path, "", "file is empty")
    return validate_scenario(raw, path)


# The robot nodes of a process each load the team's file: it is parsed once per content, since team_50 took
# each node about 0.2 s of CPU in pure-Python YAML and validation, most of a 13-robot process's start-up. A
# scenario is never changed once validated, so the nodes share it.
_scenario_from_content = functools.lru_cache(maxsize=4)(_scenario_from_text)


def load_scenario_parameter(path: str) -> Scenario:
    """A node's ``scenario_file`` parameter, loaded and validated (InputError naming file and field)."""
    if not path:
        raise InputError("parameters", "scenario_file", "not set")
    return _scenario_from_content(_read_text(Path(path)), path)
