#!/usr/bin/env python3
"""Soak the physical team: many seeds x trials of the in-process team, every tick checked.

    python scripts/soak.py [--scenarios scenario_1,scenario_2,scenario_3] [--seeds 20] [--trials 500]
                           [--random 0] [--train-trials 10000] [--workers 1] [--out FILE]

Each job is one experiment (a scenario, a seed: its placement and its 10,000-trial tables from the
fast trainer, as run_team trains them) run for ``--trials`` trials by the world sequencer in checking
mode (world.invariants) and the non-learning robot agents. ``--random N`` adds N random valid
scenarios (1-20 robots, 1-80 entities; experiments.random_scenarios) per paper scenario and seed. A job that raises
(an invariant or any other error) is a failure, named by scenario, seed, trial, tick and error; its
remaining trials are not run. The summary goes to stdout and, after every job, to ``--out`` (JSON).
Exit 0 when nothing failed, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from social_foraging.core.refcounts import use_plain_refcounts  # noqa: E402
from social_foraging.errors import InputError, run_cli  # noqa: E402
from social_foraging.world.invariants import CHECK_ENV  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "config" / "scenarios"
PAPER = ("scenario_1", "scenario_2", "scenario_3")
# Random valid teams of the soak (experiments.random_scenarios): up to 20 robots and 80 entities, so
# that a trial of the in-process physical team takes seconds, not minutes.
RANDOM_ROBOTS = (1, 20)
RANDOM_ENTITIES = (1, 80)


def run_job(job: dict) -> dict:
    """One experiment: train (or reuse) its tables, run its trials in checking mode; what happened."""
    import numpy as np
    from social_foraging.core.abstract_state import state_encoding
    from social_foraging.core.policy_table import load_policy
    from social_foraging.core.scenario import experiment_placement
    from social_foraging.team.in_process import agents_acting_on, drive_team
    from social_foraging.scenario_file import load_scenario
    from social_foraging.core.trainer import CONDITIONS
    from social_foraging.team.policy import train_policy
    from social_foraging.world.invariants import InvariantViolation
    from social_foraging.world.sequencer import WorldSequencer
    from social_foraging.experiments.random_scenarios import random_scenario

    os.environ[CHECK_ENV] = "1"
    seed = job["seed"]
    scenario = load_scenario(SCENARIOS / f"{job['base']}.yaml")
    if job["variant"] is not None:
        scenario = random_scenario(np.random.default_rng([seed, job["variant"]]), robots=RANDOM_ROBOTS,
                                   entities=RANDOM_ENTITIES, name=f"{job['base']}_random")
    outcome = {**job, "scenario": scenario.name, "robots": scenario.n_robots, "entities": scenario.entities.count,
               "trials_run": 0, "completed": 0, "failure": None}
    variant = "" if job["variant"] is None else f"_v{job['variant']}"
    policy = Path(job["policy_dir"]) / f"{scenario.name}{variant}_seed{seed}_social_{job['train_trials']}.npz"
    try:
        if not policy.is_file():
            policy.parent.mkdir(parents=True, exist_ok=True)
            train_policy(scenario, CONDITIONS["social"](), seed, job["train_trials"], policy)
    except Exception as exc:   # noqa: BLE001 - a trainer failure is this job's failure, not the soak's end
        outcome["failure"] = {"trial": None, "tick": None, "sim_time": 0.0, "invariant": None,
                              "error": f"training: {type(exc).__name__}: {exc}"}
        return outcome
    tables = load_policy(policy, scenario_name=scenario.name, encoding=state_encoding(scenario))
    agents = agents_acting_on(scenario, tables, seed)
    # The soak keeps the sequencer, so a failure can name its trial and tick.
    sequencer = WorldSequencer(scenario, experiment_placement(scenario, seed), job["trials"], check_invariants=True)
    try:
        drive_team(sequencer, agents)
    except InvariantViolation as exc:
        outcome["failure"] = {"trial": exc.trial_index, "tick": exc.tick, "sim_time": exc.sim_time,
                              "invariant": exc.invariant, "error": str(exc)}
    except Exception as exc:   # noqa: BLE001 - a soak names every crash and goes on with the next job
        outcome["failure"] = {"trial": sequencer.trial_index, "tick": sequencer.tick,
                              "sim_time": sequencer.world.time, "invariant": None,
                              "error": f"{type(exc).__name__}: {exc}",
                              "traceback": traceback.format_exc(limit=-4)}
    outcome["trials_run"] = len(sequencer.records)
    outcome["completed"] = sum(r.completed for r in sequencer.records)
    return outcome


def _outcomes(jobs: list[dict], workers: int):
    """Run the jobs on ``workers`` processes, yielding each outcome as it is ready.

    A worker that dies (a signal, a crash of native code) breaks the pool: the jobs it left unfinished
    are run once more on a new pool, and a job that breaks a pool twice is a failure of its own, so the
    soak neither hangs nor ends on it.
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool
    pending, broke_before = list(jobs), set()
    while pending:
        retry = []
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=use_plain_refcounts) as pool:
            futures = {pool.submit(run_job, job): job for job in pending}
            for future in as_completed(futures):
                job = futures[future]
                key = (job["base"], job["seed"], job["variant"])
                try:
                    yield future.result()
                except BrokenProcessPool:
                    if key in broke_before:
                        yield {**job, "scenario": job["base"], "trials_run": 0, "completed": 0, "failure": {
                            "trial": None, "tick": None, "sim_time": 0.0, "invariant": None,
                            "error": "its worker process died twice (a signal or a native crash)"}}
                    else:
                        broke_before.add(key)
                        retry.append(job)
        pending = retry


def failure_line(outcome: dict) -> str:
    """``scenario_2 seed 0: trial 4, tick 2851 (t=712.50 s): KeyError: 0``."""
    f = outcome["failure"]
    where = outcome["scenario"] + ("" if outcome["variant"] is None else f" (variant {outcome['variant']})")
    name = f"invariant '{f['invariant']}'" if f["invariant"] else f["error"]
    if f["trial"] is None:
        return f"{where} seed {outcome['seed']}: {name}"
    return f"{where} seed {outcome['seed']}: trial {f['trial']}, tick {f['tick']} (t={f['sim_time']:.2f} s): {name}"


def summary(outcomes: list[dict], wall: float) -> dict:
    """Trials run, completed and failed over all finished jobs."""
    return {"jobs": len(outcomes), "trials_run": sum(o["trials_run"] for o in outcomes),
            "trials_completed": sum(o["completed"] for o in outcomes),
            "failures": [failure_line(o) for o in outcomes if o["failure"]], "wall_seconds": round(wall, 1),
            "outcomes": outcomes}


def main() -> int:
    """Parse the command line, run the jobs with a progress bar, print and save the summary."""
    from tqdm import tqdm
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", default=",".join(PAPER), help="paper scenarios (names in config/scenarios)")
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 per scenario (default 20)")
    parser.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--trials", type=int, default=500, help="trials per experiment (default 500)")
    parser.add_argument("--random", type=int, default=0, help="random valid scenarios per paper scenario and seed")
    parser.add_argument("--random-trials", type=int, default=50, help="trials per random-scenario experiment (default 50)")
    parser.add_argument("--train-trials", type=int, default=10000, help="fast-trainer trials per policy")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--policy-dir", type=Path, default=REPO / "results" / "policies", help="policy cache")
    parser.add_argument("--out", type=Path, default=REPO / "results" / "soak" / "soak.json", help="summary JSON")
    args = parser.parse_args()
    bases = [s for s in args.scenarios.split(",") if s]
    for base in bases:
        if not (SCENARIOS / f"{base}.yaml").is_file():
            raise InputError("command line", "--scenarios", f"no scenario file {SCENARIOS / base}.yaml")
    for name in ("seeds", "trials", "train_trials", "workers", "random_trials"):
        if getattr(args, name) < 1:
            raise InputError("command line", f"--{name.replace('_', '-')}", "must be >= 1")
    if args.random < 0 or args.first_seed < 0:
        raise InputError("command line", "--random" if args.random < 0 else "--first-seed", "must be >= 0")
    common = {"train_trials": args.train_trials, "policy_dir": str(args.policy_dir)}
    # Seed-major order, so a soak stopped early has covered every scenario about equally.
    jobs = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        for base in bases:
            jobs.append({"base": base, "seed": seed, "variant": None, "trials": args.trials, **common})
            jobs += [{"base": base, "seed": seed, "variant": v, "trials": args.random_trials, **common}
                     for v in range(args.random)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    outcomes: list[dict] = []
    bar = tqdm(total=sum(j["trials"] for j in jobs), desc="soak", unit="trial", file=sys.stderr)
    for outcome in _outcomes(jobs, args.workers):
        outcomes.append(outcome)
        bar.update(outcome["trials"])
        if outcome["failure"]:
            bar.write(f"FAILED: {failure_line(outcome)}")
        tmp = args.out.with_name(f".{args.out.name}.tmp")
        tmp.write_text(json.dumps(summary(outcomes, time.monotonic() - started), indent=1), encoding="utf-8")
        os.replace(tmp, args.out)
    bar.close()
    result = summary(outcomes, time.monotonic() - started)
    print(f"soak: {result['jobs']} experiments, {result['trials_run']} trials run, "
          f"{result['trials_completed']} completed, {len(result['failures'])} failures "
          f"({result['wall_seconds']:.0f} s wall); summary in {args.out}")
    for line in result["failures"]:
        print(f"failure: {line}")
    return 1 if result["failures"] else 0


if __name__ == "__main__":
    run_cli(main)
