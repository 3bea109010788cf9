"""A team run's plan: the checked options and scenario, the policy, and the one parameter file every
node starts from (``team_params.yaml``), on this host or any other.

Every input is checked here, before any process starts: a bad one is one ``InputError`` line.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from social_foraging.core.policy_table import PolicyTables
from social_foraging.core.scenario import Scenario, experiment_placement, scenario_hash
from social_foraging.core.social_structure import build_social_structure
from social_foraging.atomic_write import write_text_atomic
from social_foraging.team.options import TeamOptions, validate
from social_foraging.team.policy import ensure_policy


def recorded_topics(scenario: Scenario, view: bool = False) -> list[str]:
    """What the bag keeps: the world's ticks (each with every active robot's pose: one message per tick
    instead of m pose topics, which the world then need not publish), the commands the world applied
    (``/world/commands``: one message per tick instead of m step_acks, which then go to the world alone;
    cmd_vel and gripper repeat them, and are not published), the entities, trial events, markers, roles and
    actions; with the view, its markers too (the scene, roles and targets included, for a bag opened in
    Foxglove or RViz)."""
    topics = ["/clock", "/world/tick", "/world/commands", "/world/entities", "/world/trial", "/world/markers"] + (
        ["/view/markers"] if view else [])
    for robot in scenario.robots:
        topics += [f"/robot_{robot.id}/{name}" for name in ("role", "action")]
    return topics


# -- parameter files -------------------------------------------------------------------------
def robot_parameters(scenario: Scenario, scenario_path: Path, robot_id: int, options: TeamOptions, policy: Path,
                     run_dir: Path) -> dict:
    """The robot node's ros__parameters, derived from the scenario file (no second copy of it)."""
    structure = build_social_structure(scenario)
    spec = scenario.robots[robot_id - 1]
    learning = scenario.learning
    return {
        "robot_id": robot_id, "scenario_file": str(scenario_path.resolve()),
        "type": spec.type, "rank": int(structure.rank[robot_id - 1]), "affiliation": spec.affiliation,
        "alpha": learning.alpha, "gamma": learning.gamma,
        "temperature_initial": learning.temperature.initial, "temperature_final": learning.temperature.final,
        "temperature_decay_trials": learning.temperature.decay_trials,
        "policy_file": str(policy.resolve()), "scenario_hash": scenario_hash(scenario),
        "force_policy": options.force_policy, "learn": options.learn,
        "save_policy_file": str(run_dir / f"policy_robot_{robot_id}.npz") if options.learn else "",
        "condition": options.condition, "seed": options.seed, "lockstep": options.lockstep,
        "control_period": options.control_period, "executor": options.executor,
        "pose_source": options.pose_source, "world_silence_timeout": options.world_silence_timeout,
        "summary_file": str(run_dir / f"robot_{robot_id}.json"),
    }


def world_parameters(scenario_path: Path, options: TeamOptions, run_dir: Path, recorder_topics=()) -> dict:
    """world_sim's ros__parameters; ``recorder_topics``: what the world waits for the recorder to subscribe."""
    return {
        "scenario_file": str(scenario_path.resolve()), "seed": options.seed,
        "trials": options.trials, "lockstep": options.lockstep, "real_time_factor": options.rtf,
        "control_period": options.control_period, "physics_dt": options.physics_dt, "executor": options.executor,
        "step_timeout": options.step_timeout, "trial_timeout": options.trial_timeout,
        "summary_file": str(run_dir / "world.json"), "recorder_topics": ",".join(recorder_topics),
    }


def write_parameter_file(path: Path, parameters: dict) -> None:
    """One ``/**: ros__parameters:`` YAML file."""
    write_text_atomic(path, yaml.safe_dump({"/**": {"ros__parameters": parameters}}, sort_keys=False))


def team_parameter_document(world: dict, robots: dict[int, dict]) -> dict:
    """One parameter file for the whole team: what every robot shares under ``/**``, then each robot's
    own values under ``/robot_<id>/robot`` and the world's under ``/world_sim`` (later entries win).

    Nodes ignore ``/**`` values they do not declare, so the robots' shared values do not reach world_sim.
    """
    shared = {k: v for k, v in next(iter(robots.values())).items() if all(r.get(k) == v for r in robots.values())}
    document = {"/**": {"ros__parameters": shared}}
    for robot_id, parameters in robots.items():
        document[f"/robot_{robot_id}/robot"] = {
            "ros__parameters": {k: v for k, v in parameters.items() if k not in shared}}
    document["/world_sim"] = {"ros__parameters": world}
    return document


# -- the plan --------------------------------------------------------------------------------
@dataclass
class TeamPlan:
    """What a run starts from: the checked scenario, its placement and policy, and the team's parameter file."""

    scenario: Scenario
    placement: np.ndarray
    policy_path: Path
    trained: bool
    policy: PolicyTables
    run_dir: Path
    stamp: str
    record: bool
    team_params: Path


def prepare_team(options: TeamOptions, say=print) -> TeamPlan:
    """Validate, train (or reuse) the policy, and write the run directory's ``team_params.yaml``: the one
    parameter file every node of the team starts from, on this host or any other."""
    scenario = validate(options)
    placement = experiment_placement(scenario, options.seed)
    policy_path, policy, trained = ensure_policy(scenario, options, say)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = (Path(options.run_dir) if options.run_dir
               else options.results_root() / "team_runs" / f"{scenario.name}_seed{options.seed}_{stamp}")
    run_dir.mkdir(parents=True, exist_ok=True)
    scenario_path = options.scenario_file()
    team_params = run_dir / "team_params.yaml"
    write_text_atomic(team_params, yaml.safe_dump(team_parameter_document(
        world_parameters(scenario_path, options, run_dir, recorded_topics(scenario, options.view is not None) if options.record else ()),
        {r.id: robot_parameters(scenario, scenario_path, r.id, options, policy_path, run_dir)
         for r in scenario.robots}), sort_keys=False))
    return TeamPlan(scenario, placement, policy_path, trained, policy, run_dir, stamp, options.record, team_params)
