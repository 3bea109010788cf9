"""Mutants of scenario files, and the rule every mutant must follow: refused in one line, or it runs.

A mutant is a base scenario file (a third of them with an ``observation:`` block added) with one to
three of its fields deleted or changed: to a hostile
value (null, -1, 0, 1, 0.5, 1e308, NaN, inf, a huge integer, true, a string, a list, a mapping), to
half or twice its number, or to a bound of its range (``RANGES``), so that some mutants are valid and
run, at the ranges' edges too. A field is drawn by walking down from the document's root, at each
mapping or list stopping there or going into one of its entries, so that whole sections, single
numbers and matrix rows are all drawn.

The bases are the paper's three scenario files unless others are given (the suite and the script add
a ten-robot team). ``check_mutant`` writes the mutant as YAML and loads it. A refusal must be one
``InputError`` line naming the file and a field. An accepted mutant trains ``TRAIN_TRIALS`` trials
with the fast trainer, goes through a policy file and back, and runs one physical trial in process
(pymunk world and robot agents, ``team.in_process``), within ``TRIAL_TIMEOUT`` s of sim time. Any
other exception is a fault of the code, not of the file. The suite (``test/test_scenario_fuzz.py``, the generators drawn by
hypothesis) and the long run (``scripts/fuzz_scenarios.py``, one generator per mutant) draw mutants
with ``mutate``.
"""

from __future__ import annotations

import copy
import functools
import math
import random
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from social_foraging.core.policy_table import load_policy, save_policy, tables_from_result
from social_foraging.core.scenario import RANGES, Range, place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.errors import InputError
from social_foraging.resources import shipped_scenario
from social_foraging.team.in_process import agents_acting_on, run_local_team
from social_foraging.scenario_file import load_scenario

PAPER_SCENARIOS = tuple(shipped_scenario(f"scenario_{k}") for k in (1, 2, 3))
DELETE = "<delete>"
HOSTILE = (None, -1, 0, 1, 0.5, 1e308, -1e308, math.nan, math.inf, -math.inf, 10 ** 400, True, "text", "",
           [1, 2], [], {"a": 1}, {}, DELETE)
TRAIN_TRIALS = 10
# Sim seconds a mutant's physical trial may take (a team on 10-trial tables is slow; the bound keeps an
# accepted mutant to a few thousand ticks, whatever its speeds and sizes).
TRIAL_TIMEOUT = 300.0
SEED = 0


@dataclass(frozen=True)
class Mutant:
    """A base file's document with its edits applied: (path, value) pairs, value ``DELETE`` removing the field."""

    base: str
    edits: tuple[tuple[tuple, object], ...]
    raw: dict

    def describe(self) -> str:
        """``scenario_2: robots[1].type = [1, 2]; learning deleted``."""
        return f"{self.base}: " + "; ".join(f"{field_name(p)} deleted" if v is DELETE else f"{field_name(p)} = {v!r}"
                                            for p, v in self.edits)


def field_name(path: tuple) -> str:
    """The validator's name of the field at ``path``: ``robots[1].physical_rank.sensing``."""
    return "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")


@dataclass(frozen=True)
class Outcome:
    """What a mutant did: refused (with the one line) or ran (the physical trial's record)."""

    refusal: str | None
    completed: bool = False
    completion_time: float = 0.0


@functools.lru_cache(maxsize=None)
def load_bases(paths: tuple[Path, ...] = PAPER_SCENARIOS) -> dict[str, dict]:
    """Base name -> parsed document of each base file (read once; callers copy before they edit)."""
    return {Path(p).stem: yaml.safe_load(Path(p).read_text(encoding="utf-8")) for p in paths}


def _children(node) -> list:
    if isinstance(node, dict):
        return list(node)
    if isinstance(node, list):
        return list(range(len(node)))
    return []


def _leaves(node) -> int:
    keys = _children(node)
    return sum(_leaves(node[k]) for k in keys) if keys else 1


def _draw_path(rnd, raw: dict) -> tuple:
    """A field of ``raw``: from the root, stop at a container (weight 1) or go into one of its entries
    (weight the square root of the fields beneath it, so that neither the few top-level fields nor the
    many matrix entries take most of the draws)."""
    path: tuple = ()
    node = raw
    while True:
        keys = _children(node)
        if not keys:
            return path
        options = keys if not path else [None, *keys]      # None: mutate this container itself
        weights = [1.0 if k is None else math.sqrt(_leaves(node[k])) for k in options]
        key = rnd.choices(options, weights)[0]
        if key is None:
            return path
        path += (key,)
        node = node[key]


def _scaled(current, factor: float):
    """``current`` times ``factor`` (an int stays an int); anything but a number becomes ``factor``."""
    if isinstance(current, bool) or not isinstance(current, (int, float)):
        return factor
    if isinstance(current, int):
        return current * 2 if factor > 1 else current // 2     # exact for any int, however large
    return current * factor


def range_of(path: tuple) -> Range | None:
    """The ``RANGES`` entry of the field at ``path`` (None for a field without one)."""
    name = field_name(path)
    for pattern, allowed in RANGES.items():
        regex = re.escape(pattern).replace(re.escape("[i][j]"), r"\[\d+\]\[\d+\]")
        if re.fullmatch(re.sub(r"<[a-z]+>", r"[^.\[]+", regex), name):
            return allowed
    return None


def _new_value(rnd, path: tuple, current):
    """Half the time a hostile value (or a deletion), else the number halved or doubled, or a bound of its
    range: the valid mutants run, at the ranges' edges too."""
    draw = rnd.random()
    if draw < 0.5:
        return rnd.choice(HOSTILE)
    allowed = range_of(path)
    if draw < 0.75 or allowed is None:
        return _scaled(current, rnd.choice((0.5, 2.0)))
    return rnd.choice((allowed.low, allowed.high))


def _parent(raw: dict, path: tuple):
    for key in path[:-1]:
        raw = raw[key]
    return raw


def _apply(raw: dict, path: tuple, value) -> None:
    parent = _parent(raw, path)
    if value is DELETE:
        del parent[path[-1]]
    else:
        parent[path[-1]] = copy.deepcopy(value)


def _observation_block(rnd) -> dict:
    """An ``observation:`` block with each field present or not, at a value inside its range (the mutations
    that follow take some of them out)."""
    block = {}
    for key in ("entity_range", "robot_range", "pose_noise"):
        if rnd.random() < 0.7:
            allowed = RANGES[f"observation.{key}"]
            high = allowed.high if math.isfinite(allowed.high) else 4.0 * allowed.low + 8.0
            block[key] = rnd.choice((allowed.low, round(rnd.uniform(allowed.low, high), 3), allowed.high))
    if rnd.random() < 0.5:
        block["memory"] = rnd.random() < 0.5
    return block


def mutate(rnd: random.Random, bases: dict[str, dict]) -> Mutant:
    """One of ``bases`` (``load_bases``) with 1-3 fields changed (``_new_value``) or deleted, drawn from ``rnd``;
    a third of the mutants first get an ``observation:`` block (``_observation_block``), so that its fields
    are mutated too (it is listed among the edits)."""
    base = rnd.choice(sorted(bases))
    raw = copy.deepcopy(bases[base])
    edits = []
    if rnd.random() < 1.0 / 3.0:
        raw["observation"] = _observation_block(rnd)
        edits.append((("observation",), copy.deepcopy(raw["observation"])))
    for _ in range(rnd.randint(1, 3)):
        path = _draw_path(rnd, raw)
        value = _new_value(rnd, path, _parent(raw, path)[path[-1]])
        _apply(raw, path, value)
        edits.append((path, value))
    return Mutant(base, tuple(edits), raw)


def check_mutant(mutant: Mutant, directory: Path) -> Outcome:
    """Write ``mutant`` to ``directory`` and hold it to the rule (module docstring).

    Returns the outcome; an AssertionError when a refusal is not one line naming the file and a field;
    any other exception is the code's fault and propagates.
    """
    path = Path(directory) / f"{mutant.base}_mutant.yaml"
    path.write_text(yaml.safe_dump(mutant.raw, sort_keys=False), encoding="utf-8")
    try:
        scenario = load_scenario(path)
    except InputError as error:
        line = str(error)
        assert "\n" not in line, line
        assert error.source == str(path) and error.field, line
        return Outcome(refusal=line)
    condition = Condition.social_default()
    placement = place_entities(scenario, np.random.default_rng(SEED))
    result = run_experiment(scenario, condition, placement, TRAIN_TRIALS, np.random.default_rng(SEED))
    policy_path = Path(directory) / f"{mutant.base}_policy.npz"
    save_policy(policy_path, tables_from_result(scenario, condition, result))
    tables = load_policy(policy_path, scenario_name=scenario.name)
    run = run_local_team(scenario, placement, agents_acting_on(scenario, tables, SEED), 1,
                         trial_timeout=TRIAL_TIMEOUT)
    assert len(run.records) == 1, f"{len(run.records)} trial records"
    return Outcome(refusal=None, completed=run.records[0].completed,
                   completion_time=run.records[0].completion_time)
