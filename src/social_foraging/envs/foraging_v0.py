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

import numpy as np
from pettingzoo import AECEnv, ParallelEnv

from social_foraging.core import abstract_sim as sim
from social_foraging.core import kernels
from social_foraging.core.actions import N_ACTIONS, N_ROLES
from social_foraging.core.q_table import fresh_row
from social_foraging.core.scenario import Scenario
from social_foraging.core.trainer import build_team_arrays, kernel_generators
from social_foraging.envs.arguments import check_positive, check_render_mode, resolve_condition, resolve_scenario
from social_foraging.envs.turns import TRIAL_OVER, TIMED_OUT, DecisionAECEnv, TurnParallelEnv

NAME = "foraging_v0"
DEFAULT_TIMEOUT = 3600.0
__all__ = ["AbstractTask", "TIMED_OUT", "TRIAL_OVER", "env", "parallel_env", "raw_env"]


class AbstractTask:
    """One trial of the abstract simulator at a time, stopped at every decision for the caller to take."""

    def __init__(self, scenario: Scenario, condition, timeout: float, observation_seed: int = 0) -> None:
        self.scenario = scenario
        self.team = build_team_arrays(scenario, condition)
        self.m = scenario.n_robots
        self.n = scenario.entities.count
        self.timeout = float(timeout)
        self.kernels = kernels.fast()
        team = self.team
        # External mode: no tables, visited set or generator (the caller learns and chooses); only arrays and
        # numbers cross into the compiled loop (a typed container or a generator costs ~20 us a call).
        self._fixed = (team.rp_f, team.rp_i, team.static_masks, team.role_pref, team.rank_order, team.home,
                       team.entity_radius, team.cluster_gap, team.flags, team.learn, team.dims, team.sweeping_useful,
                       team.obs_f, team.obs_i, kernel_generators(scenario, observation_seed), fresh_row(team.q_floor), np.zeros(sim.N_COUNTERS, dtype=np.int64),
                       np.zeros((self.m, N_ROLES), dtype=np.int64), np.zeros((self.m, N_ACTIONS), dtype=np.int64))
        self.deliveries = np.zeros((self.n, 3))
        self.state: tuple = ()
        self._args: tuple = ()

    def reset(self, placement: np.ndarray) -> int:
        """Start a trial on ``placement``; the first decider's index (or ``TRIAL_OVER`` / ``TIMED_OUT``)."""
        self.state = self.kernels.start_trial(placement, self.m, N_ACTIONS, self.deliveries, self.team.obs_i)
        self.kernels.place_robots(self.team.rp_f, self.rs_f, self.rs_i)
        self.kernels.reset_views(self.team.rp_f, self.team.obs_i, self.state[14], self.state[18], self.state[19])
        self._args = (*self._fixed, self.deliveries, *self.state, self.timeout)
        return self._run()

    def choose(self, choice: int) -> int:
        """Carry out the pending decision's choice (0-7, or ``WAIT``); the next decider (or the trial's end)."""
        self.tally_i[sim.T_CHOICE] = choice
        return self._run()

    def _run(self) -> int:
        return int(self.kernels.run_events_external(*self._args))

    # The parts of the trial state (``abstract_sim.start_trial``'s tuple) a caller reads.
    @property
    def rs_f(self) -> np.ndarray:
        """The robots' float state (``abstract_sim.F_*`` columns)."""
        return self.state[6]

    @property
    def rs_i(self) -> np.ndarray:
        """The robots' int state (``abstract_sim.I_*`` columns)."""
        return self.state[7]

    @property
    def tally_i(self) -> np.ndarray:
        """The event loop's counts and the decision handed out (``abstract_sim.T_*``)."""
        return self.state[12]

    @property
    def now(self) -> float:
        """Simulated time of the last decision (or of the trial's end / the timeout)."""
        return float(self.state[13][sim.TF_NOW])

    @property
    def action_mask(self) -> np.ndarray:
        """The pending decision's path actions available after eq. 9 filtering."""
        return self.state[8][sim.M_ACTION]

    def decision(self, i: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Robot i's pending decision: the eq. 6 state (g, c, n(P2), n(S_P1), mu), the path actions' mask, its index."""
        s = int(self.tally_i[sim.T_STATE])
        return np.array(self.team.encoding.decode(s), dtype=np.int64), self.action_mask, s

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Robots (m, 2) at ``now`` and entities (n, 3: x, y, state: single, clustered, held, delivered), float32."""
        ent = self.state[0]
        entities = np.column_stack([ent, self.state[1][sim.E_STATUS]]).astype(np.float32)
        return self.robot_positions().astype(np.float32), entities

    def robot_positions(self) -> np.ndarray:
        """(m, 2) robot positions at ``now`` along their motion segments (the simulator's ``robot_xy``)."""
        out = np.zeros((self.m, 2))
        for i in range(self.m):
            self.kernels.robot_xy(self.rs_f, i, self.now, out[i])
        return out

    def reward(self, i: int) -> float:
        """Robot i's ended episode's reward, 0 when it has none waiting."""
        return float(self.rs_f[i, sim.F_REWARD]) if self.rs_i[i, sim.I_PENDING] else 0.0


class raw_env(DecisionAECEnv):
    """The AEC environment (see the module docstring); ``env()`` wraps it in PettingZoo's order checks."""

    metadata = {"name": NAME, "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario="scenario_2", condition: str = "social", seed: int | None = None,
                 positions: bool = False, timeout: float = DEFAULT_TIMEOUT, fixed_placement: bool = True,
                 render_mode: str | None = None) -> None:
        resolved = resolve_scenario(NAME, scenario)
        task = AbstractTask(resolved, resolve_condition(NAME, condition), check_positive(NAME, "timeout", timeout))
        super().__init__(NAME, resolved, task, seed, positions, fixed_placement, check_render_mode(NAME, render_mode))


def parallel_env(**kwargs) -> ParallelEnv:
    """The Parallel API: the same task, one decider per step (see the module docstring)."""
    return TurnParallelEnv(raw_env(**kwargs))


def env(**kwargs) -> AECEnv:
    """The AEC environment with PettingZoo's order checks (``raw_env`` for the bare one)."""
    from pettingzoo.utils import wrappers
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
