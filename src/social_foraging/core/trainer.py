"""The batch trainer: one Monte Carlo experiment = fresh learners, one placement, N trials.

``run_experiment`` packs the scenario, the social structure and the condition into arrays and runs
the abstract simulator kernel (``abstract_sim.run_trials``) compiled (``fast=True``) or as plain
Python (``fast=False``); both give identical results for the same generator state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba.typed import List

from social_foraging.core import abstract_sim as sim
from social_foraging.core import kernels
from social_foraging.core.abstract_state import StateEncoding, state_encoding
from social_foraging.core.actions import N_ACTIONS, N_ROLES, static_action_mask
from social_foraging.core.condition import Condition
from social_foraging.core.learners import clone_team_tables, new_team_tables, visited_set
from social_foraging.core.observation import robot_generators, search_grid_shape
from social_foraging.core.q_table import fresh_row
from social_foraging.core.scenario import Scenario, schedule_value
from social_foraging.core.social_structure import SocialStructure, build_social_structure

@dataclass
class ExperimentResult:
    """Per-trial outputs of one experiment (arrays of length n_trials) and the learned tables.

    ``min_value``: min over robots of V(s_0) = max_a Q^(p)(s_0, a) after the trial (the paper's
    min_V), s_0 being the robot's first state of the trial. ``distinct_states`` /
    ``distinct_state_actions``: cumulative number of distinct abstract states / (state, path action)
    pairs in which any robot of the team decided (the union). ``robot_states`` /
    ``robot_state_actions``: the same counted per robot and summed over the team (the entries of
    the robots' own tables). ``role_counts``: (n_trials, m, 2) role choices per trial;
    ``action_counts``: (n_trials, m, 8) path actions chosen per trial (``actions.ACTION_NAMES``).
    ``tables``: the final ``q_table`` dict of each robot (a numba typed list, robot order).
    ``last_trial_deliveries`` (n, 3): per entity of the last trial, times delivered, delivery time,
    delivering robot index.
    """

    completion_time: np.ndarray
    distinct_states: np.ndarray
    distinct_state_actions: np.ndarray
    min_value: np.ndarray
    conflicts_avoided: np.ndarray
    aborted_actions: np.ndarray
    decisions: np.ndarray
    robot_states: np.ndarray
    robot_state_actions: np.ndarray
    role_counts: np.ndarray
    action_counts: np.ndarray
    tables: object
    last_trial_deliveries: np.ndarray


@dataclass(frozen=True)
class TeamArrays:
    """The scenario, social structure and condition packed for the simulator kernel."""

    rp_f: np.ndarray
    rp_i: np.ndarray
    static_masks: np.ndarray
    role_pref: np.ndarray
    rank_order: np.ndarray
    home: np.ndarray
    entity_radius: float
    cluster_gap: float
    flags: np.ndarray
    learn: np.ndarray
    dims: np.ndarray
    sweeping_useful: bool
    encoding: StateEncoding
    q_floor: float
    obs_f: np.ndarray
    obs_i: np.ndarray


def q_floor(scenario: Scenario) -> float:
    """Initial path Q value: below any return, -T_max / (1 - gamma).

    T_max bounds one episode's duration: a drive, a carry and a push across the field diagonal at
    the slowest speeds plus the handling times.
    """
    diagonal = math.hypot(scenario.field.width, scenario.field.height)
    longest = max(diagonal / t.speed + diagonal / min(t.carry_speed, t.sweep_speed) + t.grip_time + t.release_time
                  for t in scenario.robot_types.values())
    return -longest / (1.0 - scenario.learning.gamma)


def start_positions(scenario: Scenario) -> np.ndarray:
    """(m, 2) trial start positions: evenly spaced on the home disc's rim, robot 1 on the +x axis."""
    m = scenario.n_robots
    angles = 2.0 * np.pi * np.arange(m) / m
    r = scenario.field.home_radius
    return np.stack([scenario.field.home_x + r * np.cos(angles), scenario.field.home_y + r * np.sin(angles)], axis=1)


def observation_arrays(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The scenario's observation model for the kernel (``abstract_sim.O_*`` / ``OI_*``); off when full."""
    spec = scenario.observation
    obs_f = np.zeros(sim.N_OF)
    obs_i = np.zeros(sim.N_OI, dtype=np.int64)
    obs_f[sim.O_ENTITY_RANGE] = spec.entity_range
    obs_f[sim.O_ROBOT_RANGE] = spec.robot_range
    obs_f[sim.O_NOISE] = spec.pose_noise
    obs_f[sim.O_WIDTH] = scenario.field.width
    obs_f[sim.O_HEIGHT] = scenario.field.height
    obs_i[sim.OI_PARTIAL] = not spec.full
    obs_i[sim.OI_MEMORY] = spec.memory
    obs_i[sim.OI_COLUMNS], obs_i[sim.OI_ROWS] = search_grid_shape(scenario.field.width, scenario.field.height,
                                                                  spec.entity_range)
    return obs_f, obs_i


def kernel_generators(scenario: Scenario, seed: int) -> List:
    """The robots' noise generators (``observation.robot_generators``) as the kernel takes them; with the model
    off, one unused placeholder (nothing draws from it)."""
    generators = List()
    if scenario.observation.full:
        generators.append(np.random.default_rng(0))
    else:
        for generator in robot_generators(seed, scenario.n_robots):
            generators.append(generator)
    return generators


def build_team_arrays(scenario: Scenario, condition: Condition,
                      structure: SocialStructure | None = None) -> TeamArrays:
    """Pack everything the kernel needs; the social structure is derived when not given."""
    structure = structure or build_social_structure(scenario)
    m = scenario.n_robots
    starts = start_positions(scenario)
    rp_f = np.zeros((m, sim.N_PF))
    rp_i = np.zeros((m, sim.N_PI), dtype=np.int64)
    masks = np.zeros((m, N_ACTIONS), dtype=np.bool_)
    for i in range(m):
        t = scenario.robot_type(i)
        rp_f[i, sim.P_SPEED] = t.speed
        rp_f[i, sim.P_CARRY] = t.carry_speed
        rp_f[i, sim.P_SWEEP] = t.sweep_speed
        rp_f[i, sim.P_GRIP] = t.grip_time
        rp_f[i, sim.P_RELEASE] = t.release_time
        rp_f[i, sim.P_RADIUS] = t.radius
        rp_f[i, sim.P_START_X], rp_f[i, sim.P_START_Y] = starts[i]
        rp_f[i, sim.P_LEADER_KIN] = structure.leader_kinship[i]
        rp_i[i, sim.IP_CAPACITY] = t.capacity
        rp_i[i, sim.IP_RANK] = structure.rank[i]
        # Leaders exist only with social knowledge; without it no robot follows another.
        rp_i[i, sim.IP_LEADER] = structure.leader[i] if condition.social else -1
        masks[i] = static_action_mask(t.capacity, t.can_sweep, structure.leader[i] >= 0, condition.social)
    flags = np.zeros(sim.N_FLAGS, dtype=np.int64)
    flags[sim.FLAG_ROLE_PREFERENCE] = condition.role_preference
    flags[sim.FLAG_FILTERING] = condition.filtering
    flags[sim.FLAG_LEADER_REWARD] = condition.leader_reward and condition.social
    flags[sim.FLAG_OPTIMISTIC] = condition.optimistic_update
    flags[sim.FLAG_TEMPORAL] = condition.temporal_tiebreak
    flags[sim.FLAG_MU] = condition.mu_in_state
    learning = scenario.learning
    learn = np.zeros(sim.N_LEARN)
    learn[sim.L_ALPHA] = learning.alpha
    learn[sim.L_GAMMA] = learning.gamma
    learn[sim.L_W] = learning.temporal_weight
    learn[sim.L_LEADER_WEIGHT] = scenario.social.leader_reward_weight
    learn[sim.L_LEADER_RADIUS] = scenario.social.leader_radius
    encoding = state_encoding(scenario)
    dims = np.array([encoding.cluster_levels, encoding.n_p2 + 1, encoding.n_s_p1 + 1], dtype=np.int64)
    ent = scenario.entities
    # A swept single ends centre-to-centre halfway between touching and the cluster distance.
    cluster_gap = 0.5 * (2.0 * ent.radius + ent.cluster_distance)
    obs_f, obs_i = observation_arrays(scenario)
    return TeamArrays(
        rp_f=rp_f, rp_i=rp_i, static_masks=masks,
        role_pref=np.ascontiguousarray(structure.role_preference, dtype=float),
        rank_order=np.argsort(structure.rank, kind="stable").astype(np.int64),
        home=np.array([scenario.field.home_x, scenario.field.home_y, scenario.field.home_radius]),
        entity_radius=ent.radius, cluster_gap=cluster_gap, flags=flags, learn=learn, dims=dims,
        sweeping_useful=scenario.count_of_type("P2") > 0, encoding=encoding, q_floor=q_floor(scenario),
        obs_f=obs_f, obs_i=obs_i)


def trial_schedules(scenario: Scenario, first_trial: int, n_trials: int) -> tuple[np.ndarray, np.ndarray]:
    """Boltzmann temperature and exploration probability for each trial index."""
    learning = scenario.learning
    indices = range(first_trial, first_trial + n_trials)
    temperature = learning.temperature
    exploration = learning.exploration
    taus = np.array([schedule_value(temperature.initial, temperature.final, temperature.decay_trials, k)
                     for k in indices])
    epsilons = np.array([schedule_value(exploration.initial, exploration.final, exploration.decay_trials, k)
                         for k in indices])
    return taus, epsilons


def run_experiment(scenario: Scenario, condition: Condition, placement: np.ndarray, n_trials: int,
                   rng: np.random.Generator, *, fast: bool = True, observation_seed: int = 0) -> ExperimentResult:
    """Run one experiment: fresh learners (role Q = 0, path Q = floor), ``n_trials`` trials on ``placement``.

    ``placement``: (n, 2) entity positions (``place_entities``), the same for every trial.
    ``fast=False`` runs the identical kernels as plain Python (slow; for checks). Under partial observability
    (the scenario's ``observation:`` block) each robot's noise comes from its own generator,
    ``observation.robot_generators(observation_seed, m)``; ``rng`` drives learning alone.
    """
    if n_trials < 1:
        raise ValueError("n_trials must be >= 1")
    placement = np.ascontiguousarray(placement, dtype=float)
    if placement.shape != (scenario.entities.count, 2):
        raise ValueError(f"placement must have shape ({scenario.entities.count}, 2), got {placement.shape}")
    team = build_team_arrays(scenario, condition)
    m = scenario.n_robots
    tables = new_team_tables(m)
    counters = np.zeros(sim.N_COUNTERS, dtype=np.int64)
    taus, epsilons = trial_schedules(scenario, 0, n_trials)
    role_counts = np.zeros((n_trials, m, N_ROLES), dtype=np.int64)
    action_counts = np.zeros((n_trials, m, N_ACTIONS), dtype=np.int64)
    results = np.zeros((n_trials, sim.N_RESULTS))
    deliveries = np.zeros((scenario.entities.count, 3))
    kernel_set = kernels.fast() if fast else kernels.plain()
    kernel_set.run_trials(placement, team.rp_f, team.rp_i, team.static_masks, team.role_pref, team.rank_order,
                          team.home, team.entity_radius, team.cluster_gap, team.flags, team.learn, team.dims,
                          team.sweeping_useful, team.obs_f, team.obs_i, kernel_generators(scenario, observation_seed),
                          tables, fresh_row(team.q_floor), visited_set(), counters, taus,
                          epsilons, 0, rng, role_counts, action_counts, results, deliveries)
    return ExperimentResult(
        completion_time=results[:, sim.R_COMPLETION].copy(),
        distinct_states=results[:, sim.R_STATES].astype(np.int64),
        distinct_state_actions=results[:, sim.R_STATE_ACTIONS].astype(np.int64),
        min_value=results[:, sim.R_MIN_VALUE].copy(),
        conflicts_avoided=results[:, sim.R_CONFLICTS_AVOIDED].astype(np.int64),
        aborted_actions=results[:, sim.R_ABORTS].astype(np.int64),
        decisions=results[:, sim.R_DECISIONS].astype(np.int64),
        robot_states=results[:, sim.R_ROBOT_STATES].astype(np.int64),
        robot_state_actions=results[:, sim.R_ROBOT_STATE_ACTIONS].astype(np.int64),
        role_counts=role_counts, action_counts=action_counts, tables=tables, last_trial_deliveries=deliveries)


def completion_time_on_tables(scenario: Scenario, condition: Condition, placement: np.ndarray, tables,
                              trial_index: int, rng: np.random.Generator, *, learn: bool = False,
                              observation_seed: int = 0) -> float:
    """One abstract-simulator trial with a team's ``q_table`` tables (copied, never changed); its completion time (s).

    Mirrors a team acting on learned tables: at ``trial_index``'s temperature, and, unless ``learn``,
    with exploration off and no table change within the trial (alpha = 0). Noise as in ``run_experiment``.
    """
    placement = np.ascontiguousarray(placement, dtype=float)
    team = build_team_arrays(scenario, condition)
    learn_array = team.learn.copy()
    taus, epsilons = trial_schedules(scenario, trial_index, 1)
    if not learn:
        learn_array[sim.L_ALPHA] = 0.0
        epsilons[:] = 0.0
    m = scenario.n_robots
    results = np.zeros((1, sim.N_RESULTS))
    kernels.fast().run_trials(placement, team.rp_f, team.rp_i, team.static_masks, team.role_pref, team.rank_order,
                              team.home, team.entity_radius, team.cluster_gap, team.flags, learn_array, team.dims,
                              team.sweeping_useful, team.obs_f, team.obs_i,
                              kernel_generators(scenario, observation_seed), clone_team_tables(tables),
                              fresh_row(team.q_floor), visited_set(),
                              np.zeros(sim.N_COUNTERS, dtype=np.int64), taus, epsilons, trial_index, rng,
                              np.zeros((1, m, N_ROLES), dtype=np.int64), np.zeros((1, m, N_ACTIONS), dtype=np.int64),
                              results, np.zeros((scenario.entities.count, 3)))
    return float(results[0, sim.R_COMPLETION])
