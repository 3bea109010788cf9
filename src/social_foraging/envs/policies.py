"""Team policies for the environments: baselines, the paper's learners, and a standard tabular learner.

A policy sees what a PettingZoo agent sees (its observation dict, reward and info) and answers with a
choice (``envs.spaces``). ``run_trial`` drives one trial of an AEC environment with a policy:
``policy.act(i, obs, reward, info)`` at each decision of robot i, ``policy.end(i, reward,
terminated)`` when the trial ends for it, ``policy.end_trial()`` once at the end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from social_foraging.core import kernels
from social_foraging.core.actions import (N_ACTIONS, N_ROLES, PICK_CLUSTER_ME, PICK_SINGLE_ME, ROLE_OF_ACTION, SWEEP_HOME,
                                          SWEEP_ME)
from social_foraging.core.decision import N_COUNTERS
from social_foraging.core.learners import new_team_tables, visited_set
from social_foraging.core.q_table import fresh_row
from social_foraging.core.scenario import Scenario
from social_foraging.core.trainer import Condition, build_team_arrays, trial_schedules
from social_foraging.envs.spaces import N_CHOICES, WAIT


class TeamPolicy:
    """A policy for every robot of a team; the default ignores rewards and trial ends."""

    name = "policy"

    def act(self, i: int, obs: dict, reward: float, info: dict) -> int:
        """The choice of robot i at its decision."""
        raise NotImplementedError

    def end(self, i: int, reward: float, terminated: bool) -> None:
        """The trial ended for robot i with its last reward (``terminated``: completed, not timed out)."""

    def end_trial(self) -> None:
        """Every robot's trial has ended."""


class RandomPolicy(TeamPolicy):
    """Uniform over the available choices."""

    name = "random"

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._available: dict[bytes, tuple[int, ...]] = {}

    def act(self, i, obs, reward, info):
        mask = obs["action_mask"]
        key = mask.tobytes()
        available = self._available.get(key)
        if available is None:
            available = self._available[key] = tuple(int(a) for a in np.flatnonzero(mask))
        return available[int(self.rng.integers(len(available)))]


class GreedyClosestPolicy(TeamPolicy):
    """Always the nearest work: a cluster closest to me, else a single closest to me, else a sweep closest to me."""

    name = "greedy_closest"
    PREFERENCE = (PICK_CLUSTER_ME, PICK_SINGLE_ME, SWEEP_ME)

    def act(self, i, obs, reward, info):
        mask = obs["action_mask"]
        for choice in self.PREFERENCE:
            if mask[choice]:
                return choice
        return int(np.flatnonzero(mask)[0])


class PaperLearners(TeamPolicy):
    """The paper's learners (Table I), one sparse table per robot, on the environment's observations.

    Each decision calls the trainer's own kernels (``decision.learn_episode``, ``decision.choose_action``)
    with one generator shared by the team, so on the same placement and seed the trials equal
    ``trainer.run_experiment``'s. Needs ``info["state_index"]`` (``foraging_v0``, ``physical_v0``).
    """

    def __init__(self, scenario: Scenario, condition: Condition, rng: np.random.Generator) -> None:
        self.name = f"paper_{condition.label}"
        self.scenario = scenario
        self.team = build_team_arrays(scenario, condition)
        self.condition = condition
        m = scenario.n_robots
        self.tables = new_team_tables(m)
        self.fresh = fresh_row(self.team.q_floor)
        self.visited = visited_set()
        self.counters = np.zeros(N_COUNTERS, dtype=np.int64)
        self.rng = rng
        self.preference = (self.team.role_pref if condition.role_preference else np.ones((m, N_ROLES)))
        self.pending: list[tuple[int, int, int] | None] = [None] * m
        self.path_mask = np.zeros(N_ACTIONS, dtype=np.bool_)
        self.kernels = kernels.fast()
        self.trial = 0
        self._schedule()

    def _schedule(self) -> None:
        taus, epsilons = trial_schedules(self.scenario, self.trial, 1)
        self.tau, self.epsilon = float(taus[0]), float(epsilons[0])

    def _learn(self, i: int, reward: float, next_state: int, terminal: bool, role_mask, action_mask) -> None:
        s, role, a = self.pending[i]
        learn = self.team.learn
        self.kernels.learn_episode(self.tables[i], self.fresh, s, role, a, float(reward), next_state, terminal,
                                   role_mask, action_mask, learn[0], learn[1], self.condition.optimistic_update,
                                   self.trial)
        self.pending[i] = None

    def act(self, i, obs, reward, info):
        s = int(info["state_index"])
        action_mask = obs["action_mask"][:N_ACTIONS].astype(np.bool_)
        role_mask = np.array([action_mask[:SWEEP_HOME].any(), action_mask[SWEEP_HOME:].any()])
        if self.pending[i] is not None:
            self._learn(i, reward, s, False, role_mask, action_mask)
        if not role_mask.any():
            return WAIT
        a = int(self.kernels.choose_action(self.tables[i], self.fresh, s, role_mask, action_mask, self.path_mask,
                                           self.preference[i], self.tau, self.epsilon, self.team.learn[2],
                                           self.condition.temporal_tiebreak, self.rng, self.visited, self.counters))
        self.pending[i] = (s, int(ROLE_OF_ACTION[a]), a)
        return a

    def end(self, i, reward, terminated):
        if self.pending[i] is not None and terminated:
            s = self.pending[i][0]
            self._learn(i, reward, s, True, np.zeros(N_ROLES, dtype=np.bool_), np.zeros(N_ACTIONS, dtype=np.bool_))
        self.pending[i] = None

    def end_trial(self):
        self.trial += 1
        self._schedule()


class IndependentQLearners(TeamPolicy):
    """A standard baseline: one tabular Q-learner per robot over (eq. 6 state, choice), epsilon-greedy.

    Each agent learns alone (independent learners, no social knowledge): Q(s, a) += alpha (r + gamma
    max_a' Q(s', a') - Q(s, a)) over the masked choices of s', epsilon decaying geometrically per trial.
    """

    name = "independent_q"

    def __init__(self, n_robots: int, rng: np.random.Generator, alpha: float = 0.1, gamma: float = 0.9,
                 epsilon: float = 0.3, epsilon_final: float = 0.01, decay_trials: int = 500) -> None:
        self.q: list[dict[int, np.ndarray]] = [{} for _ in range(n_robots)]
        self.rng = rng
        self.alpha, self.gamma = alpha, gamma
        self.epsilon0, self.epsilon_final, self.decay_trials = epsilon, epsilon_final, decay_trials
        self.pending: list[tuple[int, int] | None] = [None] * n_robots
        self.trial = 0

    def _row(self, i: int, s: int) -> np.ndarray:
        row = self.q[i].get(s)
        if row is None:
            row = self.q[i][s] = np.zeros(N_CHOICES)
        return row

    @property
    def epsilon(self) -> float:
        """This trial's exploration probability."""
        fraction = min(self.trial / self.decay_trials, 1.0)
        return self.epsilon0 * (self.epsilon_final / self.epsilon0) ** fraction

    def act(self, i, obs, reward, info):
        s = int(info["state_index"])
        mask = obs["action_mask"].astype(np.bool_)
        row = self._row(i, s)
        if self.pending[i] is not None:
            ps, pa = self.pending[i]
            prev = self._row(i, ps)
            prev[pa] += self.alpha * (reward + self.gamma * row[mask].max() - prev[pa])
        available = np.flatnonzero(mask)
        if self.rng.random() < self.epsilon:
            a = int(available[int(self.rng.integers(len(available)))])
        else:
            values = row[available]
            a = int(available[int(self.rng.choice(np.flatnonzero(values == values.max())))])
        self.pending[i] = (s, a)
        return a

    def end(self, i, reward, terminated):
        if self.pending[i] is not None:
            ps, pa = self.pending[i]
            prev = self._row(i, ps)
            target = reward if terminated else reward + self.gamma * prev.max()
            prev[pa] += self.alpha * (target - prev[pa])
        self.pending[i] = None

    def end_trial(self):
        self.trial += 1


@dataclass(frozen=True)
class TrialOutcome:
    """What ``run_trial`` reports: the completion time (or the time at the timeout), whether the trial
    completed, and the decisions taken (agent-steps)."""

    time: float
    completed: bool
    decisions: int


def run_trial(aec_env, policy: TeamPolicy, seed: int | None = None, options: dict | None = None) -> TrialOutcome:
    """One trial of an AEC environment driven by ``policy``."""
    aec_env.reset(seed=seed, options=options)
    index = {agent: k for k, agent in enumerate(aec_env.possible_agents)}
    completed = False
    time = 0.0
    decisions = 0
    for agent in aec_env.agent_iter():
        obs, reward, terminated, truncated, info = aec_env.last()
        if terminated or truncated:
            policy.end(index[agent], reward, terminated)
            completed = terminated
            time = info["time"]
            aec_env.step(None)
        else:
            aec_env.step(policy.act(index[agent], obs, reward, info))
            decisions += 1
    policy.end_trial()
    return TrialOutcome(time, completed, decisions)
