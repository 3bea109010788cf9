"""``foraging_v0``: the paper's abstract foraging task (Sec. IV) as a PettingZoo environment.

It is the batch trainer's own event-driven simulator (``core.abstract_sim.run_events``) with the
decisions taken by the caller: the same events, the same eq. 9 filtering and abort rule, the same
per-episode reward (the negated duration of the robot's temporally abstract action, times the
leader-follower factor in the social condition, Sec. IV). One trial is one episode of the
environment: ``terminated`` when every entity is home, ``truncated`` when the next event lies past
``timeout`` seconds of simulated time.

**Turn order: the AEC API.** An agent acts when its abstract action ends, as in the simulator;
decisions are sequential even at the same instant (at t = 0 every robot chooses, in rank order, and a
lower-ranked robot's eq. 9 filtering sees what its superiors just chose), so the AEC API's
``agent_selection`` is exactly the robot the simulator asks next, and the paper's learners driven
through it give the trainer's trials draw for draw. ``parallel_env()`` wraps the same turn order in
the Parallel API with no-op turns: each step, one agent has its real action mask and every other
agent's mask allows only ``wait`` (8).

An agent's reward arrives when its episode ends, with the observation of its next decision (or at the
end of the trial). Observation and action spaces: ``envs.spaces``; ``info["state_index"]`` is the
eq. 6 state's table index, ``info["time"]`` the simulated time of the decision.

Placement: ``reset(seed=s)`` draws the entities from ``s`` (``place_entities``); a reset without a
seed keeps the placement, as one experiment of the paper runs all its trials on one placement
(``fixed_placement=False`` draws a new one every reset); ``options={"placement": array}`` sets it.
"""

from __future__ import annotations

import functools

import numpy as np
from pettingzoo import AECEnv, ParallelEnv

from social_foraging.core import abstract_sim as sim
from social_foraging.core import kernels
from social_foraging.core.actions import N_ACTIONS, N_ROLES
from social_foraging.core.q_table import fresh_row
from social_foraging.core.scenario import Scenario, place_entities
from social_foraging.core.trainer import build_team_arrays
from social_foraging.envs import spaces as sp
from social_foraging.envs.arguments import (EnvArgumentError, check_positive, check_render_mode, resolve_condition,
                                            resolve_scenario)
from social_foraging.envs.render import draw_field

NAME = "foraging_v0"
DEFAULT_TIMEOUT = 3600.0
TRIAL_OVER = -1
TIMED_OUT = -2


class AbstractTask:
    """One trial of the abstract simulator at a time, stopped at every decision for the caller to take."""

    def __init__(self, scenario: Scenario, condition, timeout: float) -> None:
        self.scenario = scenario
        self.team = build_team_arrays(scenario, condition)
        self.m = scenario.n_robots
        self.n = scenario.entities.count
        self.timeout = float(timeout)
        self.kernels = kernels.fast()
        team = self.team
        # External mode: no tables, visited set or generator (the caller learns and chooses), so that only
        # arrays and numbers cross into the compiled loop (a typed container or a generator costs ~20 us a call).
        self._fixed = (team.rp_f, team.rp_i, team.static_masks, team.role_pref, team.rank_order, team.home,
                       team.entity_radius, team.cluster_gap, team.flags, team.learn, team.dims, team.sweeping_useful,
                       None, fresh_row(team.q_floor), None, np.zeros(sim.N_COUNTERS, dtype=np.int64), 0.0, 0.0, 0,
                       None, np.zeros((self.m, N_ROLES), dtype=np.int64), np.zeros((self.m, N_ACTIONS), dtype=np.int64))
        self.deliveries = np.zeros((self.n, 3))
        self.state: tuple = ()

    def reset(self, placement: np.ndarray) -> int:
        """Start a trial on ``placement``; the first decider's index (or ``TRIAL_OVER`` / ``TIMED_OUT``)."""
        self.state = self.kernels.start_trial(placement, self.m, N_ACTIONS, self.deliveries)
        self.kernels.place_robots(self.team.rp_f, self.rs_f, self.rs_i)
        return self._run()

    def choose(self, choice: int) -> int:
        """Carry out the pending decision's choice (0-7, or ``WAIT``); the next decider (or the trial's end)."""
        self.tally_i[sim.T_CHOICE] = choice
        return self._run()

    def _run(self) -> int:
        return int(self.kernels.run_events(*self._fixed, self.deliveries, *self.state, self.timeout))

    # The parts of the trial state a caller reads.
    @property
    def rs_f(self) -> np.ndarray:
        return self.state[6]

    @property
    def rs_i(self) -> np.ndarray:
        return self.state[7]

    @property
    def tally_i(self) -> np.ndarray:
        return self.state[12]

    @property
    def now(self) -> float:
        """Simulated time of the last decision (or of the trial's end / the timeout)."""
        return float(self.state[13][sim.TF_NOW])

    @property
    def action_mask(self) -> np.ndarray:
        """The pending decision's path actions available after eq. 9 filtering."""
        return self.state[8][sim.M_ACTION]

    def entities(self) -> tuple[np.ndarray, np.ndarray]:
        """Entity positions (n, 2) and states (``abstract_sim`` codes: single, clustered, held, delivered)."""
        return self.state[0], self.state[1][sim.E_STATUS]

    def robot_positions(self) -> np.ndarray:
        """(m, 2) robot positions at ``now`` along their motion segments."""
        rs = self.rs_f
        t = self.now
        span = rs[:, sim.F_T1] - rs[:, sim.F_T0]
        frac = np.clip((t - rs[:, sim.F_T0]) / np.where(span > 0.0, span, 1.0), 0.0, 1.0)
        frac = np.where(span > 0.0, frac, 1.0)
        start = rs[:, [sim.F_X0, sim.F_Y0]]
        return start + frac[:, None] * (rs[:, [sim.F_X1, sim.F_Y1]] - start)

    def pending_reward(self, i: int) -> float:
        """Robot i's ended episode's reward, 0 when it has none waiting."""
        return float(self.rs_f[i, sim.F_REWARD]) if self.rs_i[i, sim.I_PENDING] else 0.0


class raw_env(AECEnv):
    """The AEC environment (see the module docstring); ``env()`` wraps it in PettingZoo's checks."""

    metadata = {"name": NAME, "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario="scenario_2", condition: str = "social", seed: int | None = None,
                 positions: bool = False, timeout: float = DEFAULT_TIMEOUT, fixed_placement: bool = True,
                 render_mode: str | None = None) -> None:
        super().__init__()
        self.scenario = resolve_scenario(NAME, scenario)
        self.condition = resolve_condition(NAME, condition)
        self.render_mode = check_render_mode(NAME, render_mode)
        self.positions = bool(positions)
        self.fixed_placement = bool(fixed_placement)
        self.task = AbstractTask(self.scenario, self.condition, check_positive(NAME, "timeout", timeout))
        self.possible_agents = sp.agent_names(self.scenario)
        self._obs_space = sp.observation_space(self.scenario, self.positions)
        self._act_space = sp.action_space()
        self._dims = self.task.team.dims
        self._seed = seed
        self._placement: np.ndarray | None = None
        self._rng = np.random.default_rng(seed)
        self.agents: list[str] = []

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._obs_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self._act_space

    def _next_placement(self, seed, options) -> np.ndarray:
        if options and "placement" in options:
            placement = np.ascontiguousarray(options["placement"], dtype=float)
            if placement.shape != (self.task.n, 2) or not np.isfinite(placement).all():
                raise EnvArgumentError(NAME, "options.placement",
                                       f"must be {self.task.n} finite (x, y) rows, got shape {placement.shape}")
            self._placement = placement
        elif seed is not None:
            self._rng = np.random.default_rng(seed)
            self._placement = place_entities(self.scenario, self._rng)
        elif self._placement is None or not self.fixed_placement:
            self._placement = place_entities(self.scenario, self._rng)
        return self._placement

    def reset(self, seed=None, options=None):
        """Start a trial (see the module docstring for the placement)."""
        if seed is None and self._placement is None:
            seed = self._seed
        placement = self._next_placement(seed, options)
        self.agents = self.possible_agents[:]
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos = {agent: {} for agent in self.agents}
        self._skip_agent_selection = None
        start = self._start_observation()
        self._observations = dict.fromkeys(self.agents, start)
        self._rewarded = self.agents[0]
        self._after(self.task.reset(placement))

    def _start_observation(self) -> dict:
        obs = {"observation": np.array([self.task.n, 0, self._dims[1] - 1, self._dims[2] - 1, 0], dtype=np.int64),
               "action_mask": sp.WAIT_ONLY.copy()}
        if self.positions:
            self._add_positions(obs)
        return obs

    def _add_positions(self, obs: dict) -> None:
        xy, state = self.task.entities()
        obs["robots"] = self.task.robot_positions().astype(np.float32)
        obs["entities"] = np.column_stack([xy, state]).astype(np.float32)

    def _decision_observation(self, j: int) -> tuple[dict, int]:
        """Robot j's observation of its decision and the eq. 6 state's index."""
        s = int(self.task.tally_i[sim.T_STATE])
        levels, p2_levels, s_p1_levels = self._dims
        rest, mu = divmod(s, 2)
        rest, s_p1 = divmod(rest, int(s_p1_levels))
        rest, p2 = divmod(rest, int(p2_levels))
        singles, clusters = divmod(rest, int(levels))
        obs = {"observation": np.array([singles, clusters, p2, s_p1, mu], dtype=np.int64),
               "action_mask": sp.choice_mask(self.task.action_mask)}
        if self.positions:
            self._add_positions(obs)
        return obs, s

    def _after(self, outcome: int) -> None:
        """Hand the turn to the next decider, or end the trial for everyone."""
        self.rewards[self._rewarded] = 0.0
        if outcome >= 0:
            agent = self.possible_agents[outcome]
            obs, s = self._decision_observation(outcome)
            self._observations[agent] = obs
            reward = self.task.pending_reward(outcome)
            self.rewards[agent] = reward
            self._cumulative_rewards[agent] += reward
            self._rewarded = agent
            self.infos[agent] = {"state_index": s, "time": self.task.now}
            self.agent_selection = agent
            return
        ended = self.terminations if outcome == TRIAL_OVER else self.truncations
        for i, agent in enumerate(self.possible_agents):
            reward = self.task.pending_reward(i)
            self.rewards[agent] = reward
            self._cumulative_rewards[agent] += reward
            ended[agent] = True
            self.infos[agent] = {"time": self.task.now}
        self.agent_selection = self.agents[0]

    def observe(self, agent):
        return self._observations[agent]

    def step(self, action):
        """The selected agent's choice; the simulator runs to the next decision."""
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        choice = sp.check_action(NAME, agent, action, self._observations[agent]["action_mask"])
        self._cumulative_rewards[agent] = 0.0
        self._after(self.task.choose(choice))

    def render(self):
        """The field as an RGB image (``render_mode="rgb_array"``), None without a render mode."""
        if self.render_mode is None:
            return None
        xy, state = self.task.entities()
        return draw_field(self.scenario, self.task.robot_positions(), xy, state)

    def close(self):
        pass


class TurnParallelEnv(ParallelEnv):
    """The Parallel API over an AEC environment of this package: one decider per step, no-op turns for the rest.

    Each step the agent the task asks next has its real action mask; every other live agent's mask
    allows only ``wait``, and its action is checked against that mask. Rewards, terminations and
    truncations are the AEC environment's for the same step.
    """

    def __init__(self, aec) -> None:
        self.aec = aec
        self.metadata = aec.metadata
        self.possible_agents = aec.possible_agents
        self.render_mode = aec.render_mode
        self.agents: list[str] = []

    def observation_space(self, agent):
        return self.aec.observation_space(agent)

    def action_space(self, agent):
        return self.aec.action_space(agent)

    def _observations(self) -> dict:
        decider = self.aec.agent_selection
        out = {}
        for agent in self.agents:
            obs = self.aec.observe(agent)
            out[agent] = obs if agent == decider else {**obs, "action_mask": sp.WAIT_ONLY.copy()}
        return out

    def reset(self, seed=None, options=None):
        """Start a trial (the AEC environment's placement rules)."""
        self.aec.reset(seed=seed, options=options)
        self.agents = self.aec.agents[:]
        return self._observations(), {agent: dict(self.aec.infos[agent]) for agent in self.agents}

    def step(self, actions: dict):
        """Every live agent's action (``wait`` for all but the decider; a missing one counts as ``wait``)."""
        aec = self.aec
        decider = aec.agent_selection
        if decider not in actions:
            raise EnvArgumentError(aec.metadata["name"], decider, "no action given for the agent whose turn it is")
        for agent, action in actions.items():
            if agent not in self.agents:
                raise EnvArgumentError(aec.metadata["name"], str(agent), "not a live agent of this trial")
            if agent != decider:
                sp.check_action(aec.metadata["name"], agent, action, sp.WAIT_ONLY)
        aec.step(actions[decider])
        rewards = {agent: aec.rewards[agent] for agent in self.agents}
        terminations = {agent: aec.terminations[agent] for agent in self.agents}
        truncations = {agent: aec.truncations[agent] for agent in self.agents}
        infos = {agent: dict(aec.infos[agent]) for agent in self.agents}
        observations = self._observations()
        if any(terminations.values()) or any(truncations.values()):
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self):
        return self.aec.render()

    def close(self):
        self.aec.close()


def parallel_env(**kwargs) -> ParallelEnv:
    """The Parallel API: the same task, one decider per step (see the module docstring)."""
    return TurnParallelEnv(raw_env(**kwargs))


def env(**kwargs) -> AECEnv:
    """The AEC environment with PettingZoo's order and bounds checks (``raw_env`` for the bare one)."""
    from pettingzoo.utils import wrappers
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
