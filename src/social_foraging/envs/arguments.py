"""The environments' constructor arguments, checked once: a bad one is one clear error naming it."""

from __future__ import annotations

from pathlib import Path

from social_foraging.core.scenario import Scenario
from social_foraging.core.condition import CONDITIONS, Condition
from social_foraging.errors import InputError
from social_foraging.resources import scenario_path
from social_foraging.scenario_file import load_scenario

RENDER_MODES = ("rgb_array",)


class EnvArgumentError(InputError, ValueError):
    """A bad environment argument or action; its message is one line naming the environment and the field."""


def resolve_scenario(env_name: str, scenario: str | Path | Scenario) -> Scenario:
    """A ``Scenario`` from a shipped name (``scenario_2``), a YAML path, or a ``Scenario`` itself."""
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)):
        raise EnvArgumentError(env_name, "scenario", f"expected a name or a path, got {type(scenario).__name__}")
    try:
        return load_scenario(scenario_path(scenario))
    except InputError as exc:
        raise EnvArgumentError(env_name, "scenario", str(exc)) from None


def resolve_condition(env_name: str, condition: str) -> Condition:
    """The core's Condition for ``social`` or ``non_social``."""
    if condition not in CONDITIONS:
        raise EnvArgumentError(env_name, "condition", f"must be one of {', '.join(CONDITIONS)}, got {condition!r}")
    return CONDITIONS[condition]()


def check_render_mode(env_name: str, render_mode: str | None) -> str | None:
    """None or one of ``RENDER_MODES``."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise EnvArgumentError(env_name, "render_mode", f"must be None or one of {', '.join(RENDER_MODES)}, "
                               f"got {render_mode!r}")
    return render_mode


def check_positive(env_name: str, field: str, value: float) -> float:
    """A finite positive number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise EnvArgumentError(env_name, field, f"must be a number, got {value!r}") from None
    if not number > 0.0 or number == float("inf"):
        raise EnvArgumentError(env_name, field, f"must be a finite number > 0, got {value!r}")
    return number
