"""Where the physical team's time goes, against the abstract simulator's prediction, as the team grows.

For each team (a shipped ``team_<m>`` scenario, or a scenario file), the in-process team (the same
world, agents and tick rule as the ROS lockstep run) runs on the tables run_team trains and caches.
Each trial's physical completion time is set beside the abstract simulator's prediction for the same
placement and tables (run_team's "gap" column). Every robot-tick of a running trial is then put in
one class:

- ``idle``: no action (nothing left for the robot, or yielding under eq. 9);
- ``driving``: moving, and covering at least half of the commanded distance;
- ``blocked``: commanded forward but covering less than half of it (contact with a robot or an entity);
- ``turning``: turning in place (the controller turns first when the heading error is 90 degrees or more);
- ``stopped``: an action under way but no motion commanded (gripping, releasing, or the controller
  waiting for a robot with the right of way).

The abstract model has driving (at full speed along straight lines), handling and idle time only;
``turning``, ``blocked`` and most of ``stopped`` are what the physical layer adds. The same split is
given for robot-ticks near home (within 1 m of the home disc), where the team crowds to deliver.
``scripts/physical_gap.py`` is its command line.
"""

from __future__ import annotations

import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from social_foraging.errors import InputError
from social_foraging.resources import scenario_option

CLASSES = ("driving", "turning", "blocked", "stopped", "idle")
CONDITION_CHOICES = ("social", "non_social", "both")
NEAR_HOME = 1.0           # m beyond the home disc's rim
BLOCKED_FRACTION = 0.5    # of the commanded distance


def classify(moved: float, linear: float, angular: float, busy: bool, period: float) -> str:
    """The class of one robot-tick (see the module docstring): ``moved`` m covered under the previous
    tick's command (``linear`` m/s, ``angular`` rad/s) over ``period`` s, ``busy`` when an action was under way."""
    if not busy:
        return "idle"
    if linear > 1e-6:
        return "driving" if moved >= BLOCKED_FRACTION * linear * period else "blocked"
    return "turning" if abs(angular) > 1e-6 else "stopped"


class TickClasses:
    """Observer of ``team.in_process.drive_team``: counts robot-ticks per class, overall and near home."""

    def __init__(self, scenario, agents, period: float) -> None:
        self.agents = agents
        self.period = period
        field = scenario.field
        self.home = (field.home_x, field.home_y, field.home_radius + NEAR_HOME)
        self.counts: Counter = Counter()
        self.near_home: Counter = Counter()
        self._last: dict[int, tuple[float, float]] = {}
        self._pending: dict[int, tuple[float, float, bool]] = {}     # the last tick's commands

    def __call__(self, frame, outputs) -> None:
        if not frame.trial_running:
            self._last.clear()
            return
        for rid, out in outputs.items():
            x, y, _ = frame.poses[rid]
            before = self._last.get(rid)
            self._last[rid] = (x, y)
            if before is None:
                continue
            # The command of the previous tick moved the robot from ``before`` to here.
            kind = classify(math.hypot(x - before[0], y - before[1]), *self._pending.get(rid, (0.0, 0.0, False)),
                            self.period)
            self.counts[kind] += 1
            if math.hypot(x - self.home[0], y - self.home[1]) <= self.home[2]:
                self.near_home[kind] += 1
        self._pending = {rid: (out.linear, out.angular, self.agents[rid].current is not None)
                         for rid, out in outputs.items()}


def team_files(robots: str, scenarios: str | None) -> list[Path]:
    """The scenario files to measure: ``scenarios`` (comma-separated names or files) if given, else the
    shipped ``team_<m>`` for each size in ``robots`` (comma-separated); InputError naming the option."""
    if scenarios:
        return [scenario_option(name, "--scenarios") for name in scenarios.split(",") if name]
    try:
        sizes = [int(v) for v in robots.split(",") if v]
    except ValueError:
        raise InputError("command line", "--robots", f"must be comma-separated integers, got {robots!r}") from None
    return [scenario_option(f"team_{m}", "--robots") for m in sizes]


def measure(path: Path, condition: str, trials: int, seed: int) -> dict:
    """One team (a scenario file): per-trial physical and abstract times, robot-tick classes."""
    from social_foraging.core.scenario import experiment_placement
    from social_foraging.core.condition import CONDITIONS
    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.in_process import agents_acting_on, drive_team
    from social_foraging.team.options import TeamOptions
    from social_foraging.team.policy import ensure_policy
    from social_foraging.team.report import predict_completion
    from social_foraging.world.sequencer import WorldSequencer
    scenario = load_scenario(path)
    options = TeamOptions(scenario=path, seed=seed, condition=condition)
    _, tables, _ = ensure_policy(scenario, options, say=lambda *_: None)
    agents = agents_acting_on(scenario, tables, seed)
    placement = experiment_placement(scenario, seed)
    sequencer = WorldSequencer(scenario, placement, trials, options.control_period, options.physics_dt)
    classes = TickClasses(scenario, agents, options.control_period)
    drive_team(sequencer, agents, observer=classes)
    physical = [r.completion_time for r in sequencer.records]
    abstract = [predict_completion(scenario, CONDITIONS[condition](), placement, tables,
                                   tables.next_trial_index + r.trial_index, False, seed) for r in sequencer.records]
    return {"m": scenario.n_robots, "condition": condition, "physical": physical, "abstract": abstract,
            "counts": classes.counts, "near_home": classes.near_home}


def report(rows: list[dict]) -> str:
    """The table: mean times and gap, then the share of robot-ticks per class (all, and near home)."""
    head = f"{'m':>3} {'condition':<10} {'physical s':>10} {'abstract s':>10} {'gap':>6}  " + " ".join(
        f"{c:>8}" for c in CLASSES) + "   near home: " + " ".join(f"{c:>8}" for c in CLASSES)
    lines = [head]
    for row in rows:
        physical, abstract = float(np.mean(row["physical"])), float(np.mean(row["abstract"]))
        total = sum(row["counts"].values()) or 1
        near = sum(row["near_home"].values()) or 1
        lines.append(f"{row['m']:>3} {row['condition']:<10} {physical:>10.1f} {abstract:>10.1f} "
                     f"{(physical - abstract) / abstract * 100:>+5.0f}%  "
                     + " ".join(f"{row['counts'][c] / total:>8.1%}" for c in CLASSES)
                     + f"   {near / total:>4.0%} of all: "
                     + " ".join(f"{row['near_home'][c] / near:>8.1%}" for c in CLASSES))
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    """Stacked bars of the robot-tick classes per team, with the gap in each label (PNG, atomically)."""
    from social_foraging.experiments.figures import save_png  # first: it chooses the Agg backend
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    labels = []
    bottom = np.zeros(len(rows))
    for kind in CLASSES:
        shares = np.array([row["counts"][kind] / max(1, sum(row["counts"].values())) for row in rows])
        ax.bar(range(len(rows)), shares, bottom=bottom, label=kind)
        bottom += shares
    for row in rows:
        physical, abstract = np.mean(row["physical"]), np.mean(row["abstract"])
        labels.append(f"{row['m']} robots\n{row['condition']}\ngap {(physical - abstract) / abstract * 100:+.0f}%")
    ax.set_xticks(range(len(rows)), labels)
    ax.set_ylabel("share of robot-ticks in running trials")
    ax.set_title("Physical team: where the time goes (in-process team)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    save_png(fig, path)


def gap_study(robots: str = "5,10,20", scenarios: str | None = None, condition: str = "social", trials: int = 3,
              seed: int = 0, plot_path: Path | None = None) -> str:
    """Measure every team under ``condition`` (or ``both``) with a progress bar, draw ``plot_path`` if
    given; the report to print. Bad options are an InputError naming the option, before anything runs."""
    from tqdm import tqdm
    if trials < 1:
        raise InputError("command line", "--trials", "must be >= 1")
    if condition not in CONDITION_CHOICES:
        raise InputError("command line", "--condition", f"must be one of {', '.join(CONDITION_CHOICES)}")
    paths = team_files(robots, scenarios)
    conditions = ("social", "non_social") if condition == "both" else (condition,)
    runs = [(path, c) for path in paths for c in conditions]
    rows = [measure(path, c, trials, seed) for path, c in tqdm(runs, desc="physical_gap", unit="team",
                                                               file=sys.stderr)]
    text = report(rows)
    if plot_path is not None:
        plot(rows, plot_path)
        text += f"\nplot: {plot_path}"
    return text
