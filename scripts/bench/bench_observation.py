#!/usr/bin/env python3
"""Benchmark: what a robot's observation model (a scenario's ``observation:`` block) costs per control tick.

    python scripts/bench/bench_observation.py [--sizes 20,50] [--ticks 400] [--rounds 2] [--ros]

For each team size m (the shipped ``team_<m>``) it runs the same experiment fully observed and with an
``observation:`` block (default: entity_range 4 m, robot_range 8 m, pose_noise 0.1 m, memory on),
alternating the two, ``--rounds`` times, each for ``--ticks`` control ticks (0.25 s of sim time each):

- in process (``team.in_process``): the wall ms per tick of every robot's ``RobotAgent.step`` (what the
  robot nodes compute: with the block, sensing through ``core.observation.observe`` first), the world's
  stepping left out;
- with ``--ros``: the lockstep ROS team (run_team, recorder off, 10 robots per process, one policy trained
  on the fully observed file and forced onto the other), wall ms per tick of the world's stepping. The
  block adds no topic and no message: each robot filters what it receives, one message per tick still.

It prints one line per run and, per size, ``ratio: <observed/full>`` of the mean ms per tick.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from social_foraging.core.condition import Condition
from social_foraging.core.scenario import experiment_placement
from social_foraging.errors import run_cli
from social_foraging.resources import shipped_scenario
from social_foraging.robot.agent import RobotAgent, robot_noise
from social_foraging.scenario_file import load_scenario
from social_foraging.team.in_process import observation
from social_foraging.world.sequencer import WorldSequencer

CONTROL_PERIOD = 0.25
BLOCK = {"entity_range": 4.0, "robot_range": 8.0, "pose_noise": 0.1, "memory": True}


def scenario_files(m: int, directory: Path) -> dict[str, Path]:
    """``team_<m>`` as shipped ("full") and with ``BLOCK`` added ("observed")."""
    full = shipped_scenario(f"team_{m}")
    raw = yaml.safe_load(full.read_text(encoding="utf-8"))
    raw["observation"] = BLOCK
    observed = directory / f"team_{m}_observed.yaml"
    observed.write_text(yaml.safe_dump(raw), encoding="utf-8")
    return {"full": full, "observed": observed}


def agents_ms_per_tick(path: Path, ticks: int, seed: int = 0) -> float:
    """Wall ms per tick of every agent's step over ``ticks`` ticks of the in-process team (fresh tables)."""
    scenario = load_scenario(path)
    agents = {robot.id: RobotAgent(scenario, robot.id, np.random.default_rng([seed, robot.id]), learn=False,
                                   noise_rng=robot_noise(seed, robot.id, scenario.n_robots))
              for robot in scenario.robots}
    sequencer = WorldSequencer(scenario, experiment_placement(scenario, seed), 1, CONTROL_PERIOD,
                               trial_timeout=ticks * CONTROL_PERIOD + 1.0)
    frame = sequencer.begin()
    spent = 0.0
    done = 0
    while frame is not None and done < ticks:
        obs = observation(frame)
        start = time.perf_counter()
        outputs = {rid: agents[rid].step(obs) for rid in frame.active_ids}
        spent += time.perf_counter() - start
        frame = sequencer.advance({rid: (out.linear, out.angular) for rid, out in outputs.items()},
                                  {rid: out.gripper for rid, out in outputs.items()})
        done += 1
    return 1000.0 * spent / done


def ros_ms_per_tick(path: Path, ticks: int, policy: Path, force: bool) -> float:
    """Wall ms per tick of the lockstep ROS team's stepping over one trial cut at ``ticks`` ticks."""
    from social_foraging.team.options import TeamOptions
    from social_foraging.team.run import run_team
    options = TeamOptions(scenario=path, trials=1, policy=policy, force_policy=force, record=False,
                          robots_per_process=10, trial_timeout=ticks * CONTROL_PERIOD, progress=False)
    result = run_team(options, say=lambda _line: None)
    if result.sim_seconds <= 0:
        raise SystemExit(f"bench_observation: the team did not run (run directory {result.run_dir})")
    return 1000.0 * result.wall_seconds / (result.sim_seconds / CONTROL_PERIOD)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="20,50", help="team sizes (shipped team_<m>), comma-separated")
    parser.add_argument("--ticks", type=int, default=400, help="control ticks per run")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds of the two variants")
    parser.add_argument("--ros", action="store_true", help="also the lockstep ROS team")
    args = parser.parse_args()
    sizes = [int(v) for v in args.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        measures = [("in-process agents", None)] + ([("ROS team", "ros")] if args.ros else [])
        runs = [(m, kind, r, variant) for m in sizes for kind in measures for r in range(args.rounds)
                for variant in ("full", "observed")]
        results: dict[tuple, list[float]] = {}
        policies: dict[int, Path] = {}
        for m, (label, kind), r, variant in tqdm(runs, desc="runs", unit="run"):
            files = scenario_files(m, directory)
            if kind == "ros":
                if m not in policies:
                    from social_foraging.team.policy import train_policy
                    policies[m] = train_policy(load_scenario(files["full"]), Condition.social_default(), 0, 300,
                                               directory / f"policy_{m}.npz")
                ms = ros_ms_per_tick(files[variant], args.ticks, policies[m], variant == "observed")
            else:
                ms = agents_ms_per_tick(files[variant], args.ticks)
            results.setdefault((m, label, variant), []).append(ms)
            tqdm.write(f"m={m:>3} {label:17} round {r + 1} {variant:8}: {ms:8.2f} ms per tick")
        for m in sizes:
            for label, _ in measures:
                full = statistics.mean(results[(m, label, "full")])
                observed = statistics.mean(results[(m, label, "observed")])
                print(f"m={m:>3} {label:17}: full {full:8.2f} ms, observed {observed:8.2f} ms per tick, "
                      f"ratio: {observed / full:.2f}")
    return 0


if __name__ == "__main__":
    run_cli(main)
