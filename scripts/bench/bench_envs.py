#!/usr/bin/env python3
"""Benchmark the environments on one core: foraging_v0 agent-steps/s and physical_v0 ticks/s.

Rates are per CPU second of this process (``time.process_time``), pinned to one core, so a machine
shared with other work still gives what one core does; the wall-clock rate is printed beside it.
An agent-step is one agent's action taken by the environment (an AEC ``step``; in the Parallel API
every live agent's action of a step counts). The agents choose uniformly among the available actions
(``policies.RandomPolicy``), so the figures include a cheap policy, as a user's random baseline would.
physical_v0's tick is 0.25 s of simulated time (5 pymunk substeps and every robot's controller);
its agents are greedy (``GreedyClosestPolicy``), which keeps a trial to a few hundred ticks.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from social_foraging.envs import foraging_v0, physical_v0
from social_foraging.envs.policies import GreedyClosestPolicy, RandomPolicy, run_trial
from social_foraging.errors import InputError, run_cli


class Clock:
    """CPU and wall seconds since it was made."""

    def __init__(self) -> None:
        self.cpu = time.process_time()
        self.wall = time.perf_counter()

    def cpu_seconds(self) -> float:
        return time.process_time() - self.cpu

    def wall_seconds(self) -> float:
        return time.perf_counter() - self.wall


def aec_rate(env, policy, seconds: float) -> tuple[float, float, int]:
    """Agent-steps per CPU and per wall second over whole trials (one placement, as an experiment of the
    paper) lasting at least ``seconds`` of CPU time; the trials run."""
    steps = trials = 0
    clock = Clock()
    while clock.cpu_seconds() < seconds:
        steps += run_trial(env, policy, seed=0 if trials == 0 else None).decisions
        trials += 1
    return steps / clock.cpu_seconds(), steps / clock.wall_seconds(), trials


def parallel_rate(env, policy, seconds: float) -> tuple[float, float]:
    """(parallel steps, agent-steps) per CPU second over whole trials."""
    steps = agent_steps = 0
    clock = Clock()
    while clock.cpu_seconds() < seconds:
        obs, infos = env.reset(seed=0 if steps == 0 else None)
        while env.agents:
            actions = {agent: policy.act(0, obs[agent], 0.0, infos[agent]) for agent in env.agents}
            agent_steps += len(actions)
            obs, rewards, terminations, truncations, infos = env.step(actions)
            steps += 1
    elapsed = clock.cpu_seconds()
    return steps / elapsed, agent_steps / elapsed


def physical_rate(scenario: str, seconds: float) -> tuple[float, float, int]:
    """(ticks per CPU second, per wall second, trials) of physical_v0 with greedy agents, a new placement a trial."""
    env = physical_v0.raw_env(scenario=scenario)
    trials = 0
    clock = Clock()
    ticks_before = env.task.ticks
    while clock.cpu_seconds() < seconds:
        run_trial(env, GreedyClosestPolicy(), seed=trials)
        trials += 1
    ticks = env.task.ticks - ticks_before
    return ticks / clock.cpu_seconds(), ticks / clock.wall_seconds(), trials


def main() -> int:
    """Measure and print the environments' rates."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario_2", help="scenario name or YAML path (default scenario_2)")
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time per figure (default 5)")
    args = parser.parse_args()
    if not args.seconds > 0:
        raise InputError("--seconds", "", f"must be > 0, got {args.seconds}")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})     # one core
    try:
        warm = foraging_v0.raw_env(scenario=args.scenario)
    except InputError as exc:
        raise InputError("--scenario", "", str(exc)) from None
    aec_rate(warm, RandomPolicy(np.random.default_rng(0)), 0.5)                # numba compile or cache load
    physical_rate(args.scenario, 0.5)

    for label, make in (("AEC raw_env()", foraging_v0.raw_env), ("AEC env() (PettingZoo's order checks)", foraging_v0.env)):
        cpu, wall, trials = aec_rate(make(scenario=args.scenario), RandomPolicy(np.random.default_rng(1)), args.seconds)
        print(f"foraging_v0 {args.scenario} {label}: {cpu:,.0f} agent-steps/s ({wall:,.0f} per wall second, "
              f"{trials} trials)")
    steps, agent_steps = parallel_rate(foraging_v0.parallel_env(scenario=args.scenario),
                                       RandomPolicy(np.random.default_rng(1)), args.seconds)
    print(f"foraging_v0 {args.scenario} parallel_env(): {steps:,.0f} steps/s = {agent_steps:,.0f} agent-steps/s")
    ticks, wall, trials = physical_rate(args.scenario, args.seconds)
    print(f"physical_v0 {args.scenario}: {ticks:,.0f} ticks/s ({wall:,.0f} per wall second, {trials} trials)")
    return 0


if __name__ == "__main__":
    run_cli(main, plain_refcounts=True)
