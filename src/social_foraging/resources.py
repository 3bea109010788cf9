"""Where the package's own files are, and where a run writes its own.

Shipped files (the scenarios, the Fast DDS profile) are package data, read through
``importlib.resources``: the same in a checkout and in an installed wheel. What a run produces
(policies, run directories, bags) goes under the current directory unless the user names another:
never inside the installed package.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from social_foraging.errors import InputError

_DATA = resources.files("social_foraging.data")
SCENARIO_SUFFIXES = (".yaml", ".yml")


def shipped_scenario_dir() -> Path:
    """The directory of the shipped scenario files."""
    return Path(str(_DATA / "scenarios"))


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (``scenario_2``, ``team_20``, ...)."""
    return sorted(Path(entry.name).stem for entry in (_DATA / "scenarios").iterdir()
                  if entry.name.endswith(SCENARIO_SUFFIXES))


def shipped_scenario(name: str) -> Path:
    """The file of a shipped scenario; InputError naming the known ones when there is none."""
    entry = _DATA / "scenarios" / f"{name}.yaml"
    if not entry.is_file():
        raise InputError("scenario", "", f"unknown scenario {name!r} (known: {', '.join(scenario_names())}; "
                         "or a path to a scenario YAML file)")
    return Path(str(entry))


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario given by name (``scenario_2``) or as a path: a name is what has no YAML suffix and no
    directory part and is not an existing file."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix in SCENARIO_SUFFIXES or path.exists() or len(path.parts) > 1:
        return path
    return shipped_scenario(text)


def scenario_option(name_or_path: str | Path, option: str) -> Path:
    """``scenario_path`` of a command-line option's value: an unknown name or a missing file is an
    InputError naming the option."""
    try:
        path = scenario_path(name_or_path)
    except InputError as exc:
        raise InputError("command line", option, exc.problem) from None
    if not path.is_file():
        raise InputError("command line", option, f"no scenario file {path}")
    return path


def lossy_links_profile() -> Path:
    """Fast DDS reliability timing for a team across lossy links (heartbeats every 50 ms)."""
    return Path(str(_DATA / "fastdds_lossy_links.xml"))


def results_dir() -> Path:
    """Where runs keep policies and run directories by default: ``results/`` under the current directory."""
    return Path.cwd() / "results"


def bags_dir() -> Path:
    """Where recordings go by default: ``bags/`` under the current directory."""
    return Path.cwd() / "bags"
