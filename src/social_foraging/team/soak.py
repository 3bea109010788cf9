"""The soak of the physical team: many seeds x trials of the in-process team, every tick checked.

Each job is one experiment (a scenario, a seed: its placement and its tables from the fast trainer,
as run_team trains them) run for its trials by the world sequencer in checking mode
(``world.invariants``) and the non-learning robot agents. Random valid scenarios
(``experiments.random_scenarios``) can be added per paper scenario and seed. A job that raises (an
invariant or any other error) is a failure, named by scenario, seed, trial, tick and error; its
remaining trials are not run. ``social-foraging soak`` (``scripts/soak.py``) is its command line.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
import traceback
from pathlib import Path

from social_foraging.errors import InputError
from social_foraging.resources import scenario_option, scenario_path
from social_foraging.world.invariants import CHECK_ENV

PAPER = ("scenario_1", "scenario_2", "scenario_3")
# Random valid teams of the soak (experiments.random_scenarios): up to 20 robots and 80 entities, so
# that a trial of the in-process physical team takes seconds, not minutes.
RANDOM_ROBOTS = (1, 20)
RANDOM_ENTITIES = (1, 80)


def _failure(trial=None, tick=None, sim_time: float = 0.0, invariant=None, error: str = "", **extra) -> dict:
    return {"trial": trial, "tick": tick, "sim_time": sim_time, "invariant": invariant, "error": error, **extra}


def _job_scenario(job: dict):
    """The job's scenario: the base file, or a random valid team drawn from its seed and variant."""
    import numpy as np

    from social_foraging.experiments.random_scenarios import random_scenario
    from social_foraging.scenario_file import load_scenario
    scenario = load_scenario(scenario_path(job["base"]))
    if job["variant"] is not None:
        scenario = random_scenario(np.random.default_rng([job["seed"], job["variant"]]), robots=RANDOM_ROBOTS,
                                   entities=RANDOM_ENTITIES, name=f"{scenario.name}_random")
    return scenario


def _job_policy(job: dict, scenario) -> Path:
    """The job's policy file in the cache, trained now when it is not there; keyed, as the team run's
    cache is, by the scenario's content and the kernels' sources too (``policy_cache_key``)."""
    from social_foraging.core.policy_table import policy_cache_key
    from social_foraging.core.condition import CONDITIONS
    from social_foraging.team.policy import train_policy
    variant = "" if job["variant"] is None else f"_v{job['variant']}"
    policy = Path(job["policy_dir"]) / (f"{scenario.name}{variant}_seed{job['seed']}_social_{job['train_trials']}_"
                                        f"{policy_cache_key(scenario)}.npz")
    if not policy.is_file():
        policy.parent.mkdir(parents=True, exist_ok=True)
        train_policy(scenario, CONDITIONS["social"](), job["seed"], job["train_trials"], policy)
    return policy


def run_job(job: dict) -> dict:
    """One experiment: train (or reuse) its tables, run its trials in checking mode; what happened."""
    from social_foraging.core.abstract_state import state_encoding
    from social_foraging.core.policy_table import load_policy
    from social_foraging.core.scenario import experiment_placement
    from social_foraging.team.in_process import agents_acting_on, drive_team
    from social_foraging.world.invariants import InvariantViolation
    from social_foraging.world.sequencer import WorldSequencer
    os.environ[CHECK_ENV] = "1"
    seed = job["seed"]
    scenario = _job_scenario(job)
    outcome = {**job, "scenario": scenario.name, "robots": scenario.n_robots, "entities": scenario.entities.count,
               "trials_run": 0, "completed": 0, "failure": None}
    try:
        policy = _job_policy(job, scenario)
    except Exception as exc:   # noqa: BLE001 - a trainer failure is this job's failure, not the soak's end
        outcome["failure"] = _failure(error=f"training: {type(exc).__name__}: {exc}")
        return outcome
    tables = load_policy(policy, scenario_name=scenario.name, encoding=state_encoding(scenario))
    agents = agents_acting_on(scenario, tables, seed)
    # The soak keeps the sequencer, so a failure can name its trial and tick.
    sequencer = WorldSequencer(scenario, experiment_placement(scenario, seed), job["trials"], check_invariants=True)
    try:
        drive_team(sequencer, agents)
    except InvariantViolation as exc:
        outcome["failure"] = _failure(exc.trial_index, exc.tick, exc.sim_time, exc.invariant, str(exc))
    except Exception as exc:   # noqa: BLE001 - a soak names every crash and goes on with the next job
        outcome["failure"] = _failure(sequencer.trial_index, sequencer.tick, sequencer.world.time,
                                      error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=-4))
    outcome["trials_run"] = len(sequencer.records)
    outcome["completed"] = sum(r.completed for r in sequencer.records)
    return outcome


def outcomes(jobs: list[dict], workers: int):
    """Run the jobs on ``workers`` processes, yielding each outcome as it is ready.

    A worker that dies (a signal, a crash of native code) breaks the pool: the jobs it left unfinished
    are run once more on a new pool, and a job that breaks a pool twice is a failure of its own, so the
    soak neither hangs nor ends on it. The workers choose plain reference counts (``core.refcounts``).
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    from social_foraging.core.refcounts import use_plain_refcounts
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
                        yield {**job, "scenario": job["base"], "trials_run": 0, "completed": 0, "failure": _failure(
                            error="its worker process died twice (a signal or a native crash)")}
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


def summary(finished: list[dict], wall: float) -> dict:
    """Trials run, completed and failed over all finished jobs."""
    return {"jobs": len(finished), "trials_run": sum(o["trials_run"] for o in finished),
            "trials_completed": sum(o["completed"] for o in finished),
            "failures": [failure_line(o) for o in finished if o["failure"]], "wall_seconds": round(wall, 1),
            "outcomes": finished}


def soak_jobs(bases: list[str], seeds: int, first_seed: int, trials: int, random: int, random_trials: int,
              train_trials: int, policy_dir: Path) -> list[dict]:
    """The jobs of a soak, seed-major (a soak stopped early has covered every scenario about equally).

    ``bases`` are scenario names or files; per base and seed, ``random`` random valid teams follow the
    base's own job. Bad values are an InputError naming the command-line option, before anything runs.
    """
    for base in bases:
        scenario_option(base, "--scenarios")
    for name, value in (("seeds", seeds), ("trials", trials), ("train-trials", train_trials),
                        ("random-trials", random_trials)):
        if value < 1:
            raise InputError("command line", f"--{name}", "must be >= 1")
    if random < 0 or first_seed < 0:
        raise InputError("command line", "--random" if random < 0 else "--first-seed", "must be >= 0")
    common = {"train_trials": train_trials, "policy_dir": str(policy_dir)}
    jobs = []
    for seed in range(first_seed, first_seed + seeds):
        for base in bases:
            jobs.append({"base": base, "seed": seed, "variant": None, "trials": trials, **common})
            jobs += [{"base": base, "seed": seed, "variant": v, "trials": random_trials, **common}
                     for v in range(random)]
    return jobs


def run_soak(jobs: list[dict], workers: int, out: Path) -> dict:
    """Run the jobs with a progress bar (a line for each failure as it comes), the summary saved to
    ``out`` (JSON, atomically) after every job; the final summary."""
    from tqdm import tqdm

    from social_foraging.atomic_write import write_text_atomic
    if workers < 1:
        raise InputError("command line", "--workers", "must be >= 1")
    out.parent.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    finished: list[dict] = []
    bar = tqdm(total=sum(j["trials"] for j in jobs), desc="soak", unit="trial", file=sys.stderr)
    for outcome in outcomes(jobs, workers):
        finished.append(outcome)
        bar.update(outcome["trials"])
        if outcome["failure"]:
            bar.write(f"FAILED: {failure_line(outcome)}")
        write_text_atomic(out, json.dumps(summary(finished, time.monotonic() - started), indent=1))
    bar.close()
    return summary(finished, time.monotonic() - started)


def summary_text(result: dict, out: Path) -> str:
    """``soak: <jobs> experiments, <n> trials run, ...`` and a ``failure:`` line for each failure."""
    lines = [f"soak: {result['jobs']} experiments, {result['trials_run']} trials run, "
             f"{result['trials_completed']} completed, {len(result['failures'])} failures "
             f"({result['wall_seconds']:.0f} s wall); summary in {out}"]
    return "\n".join(lines + [f"failure: {line}" for line in result["failures"]])
