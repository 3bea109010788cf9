"""The PettingZoo plumbing both environments share: an AEC environment over a task that stops at each
decision, and the Parallel API over it with no-op turns.

A task (``foraging_v0.AbstractTask``, ``physical_v0.PhysicalTask``) has ``reset(placement)`` and
``choose(choice)``, each returning the index of the robot that decides next, ``TRIAL_OVER`` or
``TIMED_OUT``; ``decision(i)`` (the eq. 6 state as 5 numbers, the 8 path actions' mask after eq. 9
filtering, the state's table index), ``reward(i)`` (robot i's ended episode's reward, 0 if none),
``now`` (simulated time), ``positions()`` (robots (m, 2), entities (n, 3)), ``n`` and ``n_robots``.
"""

from __future__ import annotations

import functools

import numpy as np
from pettingzoo import AECEnv, ParallelEnv

from social_foraging.core.scenario import Scenario, place_entities
from social_foraging.envs import spaces as sp
from social_foraging.envs.arguments import EnvArgumentError
from social_foraging.envs.render import draw_field

TRIAL_OVER = -1
TIMED_OUT = -2


class DecisionAECEnv(AECEnv):
    """AEC environment over a task: ``agent_selection`` is the robot the task asks next (see ``foraging_v0``)."""

    def __init__(self, name: str, scenario: Scenario, task, seed: int | None, positions: bool, fixed_placement: bool,
                 render_mode: str | None) -> None:
        super().__init__()
        self.metadata = {"name": name, "render_modes": ["rgb_array"], "is_parallelizable": True}
        self.scenario = scenario
        self.task = task
        self.render_mode = render_mode
        self.positions = bool(positions)
        self.fixed_placement = bool(fixed_placement)
        self.possible_agents = sp.agent_names(scenario)
        self._obs_space = sp.observation_space(scenario, self.positions)
        self._act_space = sp.action_space()
        self._seed = seed
        self._placement: np.ndarray | None = None
        self._rng = np.random.default_rng(seed)
        self._rewarded = ""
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
                raise EnvArgumentError(self.metadata["name"], "options.placement",
                                       f"must be {self.task.n} finite (x, y) rows, got shape {placement.shape}")
            self._placement = placement
        elif seed is not None:
            self._rng = np.random.default_rng(seed)
            self._placement = place_entities(self.scenario, self._rng)
        elif self._placement is None or not self.fixed_placement:
            self._placement = place_entities(self.scenario, self._rng)
        return self._placement

    def reset(self, seed=None, options=None):
        """Start a trial (placement: see ``foraging_v0``)."""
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
        self._rewarded = self.agents[0]
        outcome = self.task.reset(placement)
        start = self._observation(np.array([self.task.n, 0, self.scenario.count_of_type("P2"),
                                            self.scenario.count_of_type("S_P1"), 0], dtype=np.int64),
                                  sp.WAIT_ONLY.copy())
        self._observations = dict.fromkeys(self.agents, start)
        self._after(outcome)

    def _observation(self, state: np.ndarray, mask: np.ndarray) -> dict:
        """An observation dict that owns ``mask``."""
        obs = {"observation": state, "action_mask": mask}
        if self.positions:
            obs["robots"], obs["entities"] = self.task.positions()
        return obs

    def _after(self, outcome: int) -> None:
        """Hand the turn to the next decider, or end the trial for everyone."""
        self.rewards[self._rewarded] = 0.0
        if outcome >= 0:
            agent = self.possible_agents[outcome]
            state, action_mask, s = self.task.decision(outcome)
            self._observations[agent] = self._observation(state, sp.choice_mask(action_mask))
            reward = self.task.reward(outcome)
            self.rewards[agent] = reward
            self._cumulative_rewards[agent] += reward
            self._rewarded = agent
            self.infos[agent] = {"state_index": s, "time": self.task.now}
            self.agent_selection = agent
            return
        ended = self.terminations if outcome == TRIAL_OVER else self.truncations
        for i, agent in enumerate(self.possible_agents):
            reward = self.task.reward(i)
            self.rewards[agent] = reward
            self._cumulative_rewards[agent] += reward
            ended[agent] = True
            self.infos[agent] = {"time": self.task.now}
        self.agent_selection = self.agents[0]

    def observe(self, agent):
        return self._observations[agent]

    def step(self, action):
        """The selected agent's choice; the task runs to the next decision."""
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        choice = sp.check_action(self.metadata["name"], agent, action, self._observations[agent]["action_mask"])
        self._cumulative_rewards[agent] = 0.0
        self._after(self.task.choose(choice))

    def render(self):
        """The field as an RGB image (``render_mode="rgb_array"``), None without a render mode."""
        if self.render_mode is None:
            return None
        robots, entities = self.task.positions()
        return draw_field(self.scenario, robots, entities[:, :2], entities[:, 2].astype(np.int64))

    def close(self):
        pass


class TurnParallelEnv(ParallelEnv):
    """The Parallel API over a ``DecisionAECEnv``: one decider per step, no-op turns for the rest.

    Each step the agent the task asks next has its real action mask; every other live agent's mask
    allows only ``wait``, and its action is checked against that mask. Rewards, terminations and
    truncations are the AEC environment's for the same step.
    """

    def __init__(self, aec: DecisionAECEnv) -> None:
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
        name = aec.metadata["name"]
        decider = aec.agent_selection
        if decider not in actions:
            raise EnvArgumentError(name, decider, "no action given for the agent whose turn it is")
        for agent, action in actions.items():
            if agent not in self.agents:
                raise EnvArgumentError(name, str(agent), "not a live agent of this trial")
            if agent != decider:
                sp.check_action(name, agent, action, sp.WAIT_ONLY)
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
