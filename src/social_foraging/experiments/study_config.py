"""The one configuration of the paper's Monte Carlo study (Sec. IV), CleanRL style: every knob in a
documented dataclass, filled from the command line by ``scripts/reproduce_paper.py``."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from social_foraging.errors import InputError
from social_foraging.resources import shipped_scenario_dir

DEFAULT_SCENARIO_DIR = shipped_scenario_dir()
PAPER_SCENARIOS = ("scenario_1", "scenario_2", "scenario_3")
# The components a social condition can switch off one at a time (Sec. III.C, Table I), and mu, the
# eq. 6 state bit that says a higher-ranked robot is active (it doubles the states a team can visit).
# Readings of the paper's text (docs/model.md, "Readings of Figs. 7 and 8: pre-registration").
# How the path level explores: Table I's greedy eq. 8 (no epsilon), or epsilon-greedy in both conditions.
EXPLORATIONS = ("paper_table_1", "epsilon_both")
# What Fig. 8's "distinct states" counts: each robot's own (state, action) entries or states summed over
# the team, or the team's union of states.
STATE_COUNTS = ("robot_table_state_actions", "robot_table_states", "team_union_states")
# The teams of the report's "Beyond the paper" section (config/scenarios/team_<m>.yaml).
BEYOND_PAPER_TEAMS = ("team_2", "team_5", "team_10", "team_20", "team_50")
ABLATION_COMPONENTS = ("role_preference", "filtering", "leader_reward", "optimistic_update", "temporal_tiebreak",
                       "mu_in_state")


@dataclass(frozen=True)
class StudyConfig:
    """Everything that defines one run of the study; the same config and seed give the same data."""

    scenarios: tuple[str, ...] = PAPER_SCENARIOS
    """Scenario names (files ``<scenario_dir>/<name>.yaml``) or paths to scenario YAML files."""
    scenario_dir: str = str(DEFAULT_SCENARIO_DIR)
    """Directory holding the named scenario files."""
    experiments: int = 200
    """Monte Carlo experiments per scenario: one random placement each, fresh learners (paper: 200)."""
    trials: int = 10000
    """Learning trials per experiment; a trial ends when every entity is home (paper: 10,000)."""
    seed: int = 0
    """Root seed; experiment e of scenario s draws from SeedSequence(seed, spawn_key=(key(s), e))."""
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    """Worker processes; results do not depend on it."""
    scheduler: str | None = None
    """Address of a Dask scheduler (``tcp://HOST:PORT``) to run the experiments on instead of local worker
    processes (then ``workers`` is unused); results do not depend on it."""
    worker_timeout: float = 60.0
    """Seconds the study waits while the Dask cluster has no worker before it stops (exit 1, what finished is
    saved); local workers are not replaced, so a local study stops when its last worker is gone."""
    out: str = "results/paper"
    """Output directory for figures, CSVs, report.md and run.json; finished experiments are saved in its
    ``experiments/`` as they complete (``experiment_store``), until the report is written."""
    resume: bool = False
    """Reuse the experiments an interrupted run saved in ``out`` (those of this run's settings, scenarios
    and code only) and run just the missing ones; the results are those of an uninterrupted run."""
    ablation: bool = True
    """Also run the ablation: each social component switched off in turn."""
    ablation_scenario: str = "scenario_3"
    """Scenario of the ablation (paper's hardest case: 5 robots, 50 entities)."""
    ablation_components: tuple[str, ...] = ABLATION_COMPONENTS
    """Components switched off one at a time in the ablation."""
    convergence_scenarios: tuple[str, ...] = ("scenario_2", "scenario_3")
    """Scenarios drawn in the Fig. 7 and Fig. 8 analogues (the paper's 5-robot cases), when run."""
    final_window: int = 100
    """Final performance = mean over the last this-many trials (capped at a tenth of the trials)."""
    convergence_fraction: float = 0.9
    """Fraction of the total change of the smoothed min_V curve that marks convergence (Fig. 7: ~90%)."""
    moving_average: int = 5
    """Trailing moving-average window of the min_V convergence curve (Fig. 7: five periods)."""
    confidence: float = 0.95
    """Confidence level of every interval and band."""
    significance: float = 0.05
    """A claim comparing two conditions holds when the one-sided Welch p-value is below this."""
    fast: bool = True
    """Use the core's compiled path (False: the plain-Python reference; same outcomes, slower)."""
    exploration: str = "paper_table_1"
    """Path-level exploration reading of the main study (``EXPLORATIONS``): ``paper_table_1`` (the text's
    best support: Table I's greedy eq. 8, exploration only through the Boltzmann roles, the optimistic
    update and the masks) or ``epsilon_both`` (epsilon-greedy paths in both conditions)."""
    readings: tuple[str, ...] = EXPLORATIONS
    """Exploration readings of the report's readings table; each one other than ``exploration`` runs the
    main scenarios' two conditions once more under it."""
    state_count: str = "robot_table_state_actions"
    """What the Fig. 8 and eq. 11/12 claims of the main section count (``STATE_COUNTS``; every count is
    recorded and shown in the readings table)."""
    beyond_paper: tuple[str, ...] = ()
    """Team scenarios of the "Beyond the paper" section, social vs non-social as the team grows
    (``--beyond-the-paper``: ``BEYOND_PAPER_TEAMS``); empty = no such section."""
    beyond_experiments: int = 30
    """Monte Carlo experiments per team of the "Beyond the paper" section."""
    beyond_trials: int = 2000
    """Learning trials per experiment of the "Beyond the paper" section."""

    @property
    def effective_final_window(self) -> int:
        """The final-performance window actually used: ``final_window`` capped at trials/10, at least 1."""
        return self.final_window_for(self.trials)

    def final_window_for(self, trials: int) -> int:
        """``final_window`` capped at a tenth of ``trials``, at least 1."""
        return max(1, min(self.final_window, trials // 10))

    def scenario_path(self, scenario: str) -> Path:
        """Path of a scenario given by name or by path."""
        candidate = Path(scenario)
        if candidate.suffix in (".yaml", ".yml"):
            return candidate
        return Path(self.scenario_dir) / f"{scenario}.yaml"

    def to_json(self) -> dict:
        """The config as JSON-ready data (tuples as lists)."""
        return {key: list(value) if isinstance(value, tuple) else value
                for key, value in dataclasses.asdict(self).items()}


QUICK_OVERRIDES = {"experiments": 3, "trials": 40, "final_window": 10}
"""A tiny run for tests and smoke checks (``--quick``); explicit values still take precedence."""


def scenario_label(scenario: str) -> str:
    """Stable short name of a scenario (file stem): used in file names, tables and seeds."""
    return Path(scenario).stem if Path(scenario).suffix in (".yaml", ".yml") else scenario


def validate(config: StudyConfig) -> StudyConfig:
    """Check every value; raise InputError naming the option on the first bad one. Writes nothing."""
    for name in ("experiments", "trials", "workers", "final_window", "moving_average", "beyond_experiments",
                 "beyond_trials"):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InputError(f"--{name.replace('_', '-')}", "", f"must be a positive integer, got {value!r}")
    if not (isinstance(config.worker_timeout, (int, float)) and 0 < config.worker_timeout < math.inf):
        raise InputError("--worker-timeout", "", f"must be a positive number of seconds, "
                                                 f"got {config.worker_timeout!r}")
    if isinstance(config.seed, bool) or not isinstance(config.seed, int) or config.seed < 0:
        raise InputError("--seed", "", f"must be a non-negative integer, got {config.seed!r}")
    for name in ("convergence_fraction", "confidence", "significance"):
        value = getattr(config, name)
        if not 0.0 < value < 1.0:
            raise InputError(name, "", f"must be in (0, 1), got {value!r}")
    if config.scheduler is not None:
        from social_foraging.experiments.cluster import check_address
        check_address(config.scheduler)
    if not config.scenarios:
        raise InputError("--scenario", "", "no scenario given")
    labels = [scenario_label(s) for s in config.scenarios]
    if len(set(labels)) != len(labels):
        raise InputError("--scenario", "", f"given twice: {sorted(labels)}")
    overlap = set(labels) & {scenario_label(s) for s in config.beyond_paper}
    if overlap:
        raise InputError("--scenario", "", f"in the main study and beyond the paper: {sorted(overlap)}")
    for scenario in needed_scenarios(config):
        path = config.scenario_path(scenario)
        if not path.is_file():
            known = sorted(p.stem for p in Path(config.scenario_dir).glob("*.yaml"))
            raise InputError("--scenario", "",
                             f"unknown scenario {scenario!r} (no file {path}; known: {', '.join(known) or 'none'})")
    for name, value, known in (("--exploration", [config.exploration], EXPLORATIONS),
                               ("--readings", list(config.readings), EXPLORATIONS),
                               ("--state-count", [config.state_count], STATE_COUNTS)):
        wrong = [v for v in value if v not in known]
        if wrong:
            raise InputError(name, "", f"unknown reading {wrong[0]!r} (known: {', '.join(known)})")
    unknown = [c for c in config.ablation_components if c not in ABLATION_COMPONENTS]
    if unknown:
        raise InputError("ablation_components", "", f"unknown {unknown}; known {list(ABLATION_COMPONENTS)}")
    return config


def needed_scenarios(config: StudyConfig) -> list[str]:
    """Every scenario the study runs: the main ones, the ablation's, and those beyond the paper."""
    return (list(config.scenarios) + ([config.ablation_scenario] if config.ablation else [])
            + list(config.beyond_paper))


def check_output_dir(out: Path) -> Path:
    """Create ``out`` if needed and prove it writable (a probe file), or raise InputError."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", "", f"{out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write_probe_{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InputError("--out", "", f"cannot write to {out}: {exc.strerror or exc}") from None
    return out
