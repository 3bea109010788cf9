"""``physical_v0``: the same agents, spaces and rewards as ``foraging_v0`` on the pymunk world.

The world is ``world.sequencer.WorldSequencer`` (the one world_sim publishes and the in-process team
steps); each robot is a non-learning ``robot.agent.RobotAgent`` whose decisions are handed to the
caller: at a tick where a robot has no action running and has an ended episode to report or
something to choose, it becomes the AEC ``agent_selection`` with the eq. 6 state it observes (from
the entity list and the active robots' poses, eq. 9 filtering on the intent estimate of its superiors'
headings) and the reward of its ended episode (-duration, times the leader-follower factor when it
completed). The chosen action is then executed by the go-to-goal controller, tick by tick, until it
completes or aborts; the robots that decide at the same tick do so in id order, all on that tick's
frame. ``terminated`` when every entity is home; ``truncated`` at ``timeout`` seconds of simulated time.

With an ``observation:`` block in the scenario each robot first senses the frame (``RobotAgent.sense``):
its eq. 6 state and action mask count only what it sees and remembers, and a robot that knows of
nothing to do searches instead of deciding (``docs/model.md``, "Partial observability in the physical
team"). The ``positions`` extras stay the frame's true positions, as ``render`` draws them.
"""

from __future__ import annotations

import numpy as np
from pettingzoo import AECEnv, ParallelEnv

from social_foraging.core.actions import ROLE_OF_ACTION
from social_foraging.core.scenario import Scenario
from social_foraging.envs.arguments import check_positive, check_render_mode, resolve_condition, resolve_scenario
from social_foraging.envs.spaces import WAIT
from social_foraging.envs.turns import TIMED_OUT, TRIAL_OVER, DecisionAECEnv, TurnParallelEnv
from social_foraging.robot.agent import RobotAgent, StepOutput, robot_noise
from social_foraging.team.in_process import observation
from social_foraging.world.sequencer import WorldSequencer

NAME = "physical_v0"
DEFAULT_TIMEOUT = 3600.0


class PhysicalTask:
    """One trial on the pymunk world at a time, stopped at every decision of a robot for the caller to take."""

    def __init__(self, scenario: Scenario, condition, timeout: float, control_period: float,
                 physics_dt: float, seed: int = 0) -> None:
        """``seed``: the robots' generators are seeded (seed, robot id) and their noise generators are
        ``robot_noise(seed, robot id)``, as the team's."""
        self.scenario = scenario
        self.seed = int(seed)
        self.condition = condition
        self.timeout = float(timeout)
        self.control_period = float(control_period)
        self.physics_dt = float(physics_dt)
        self.n = scenario.entities.count
        self.n_robots = scenario.n_robots
        self.ticks = 0
        self.now = 0.0
        self._frame = None
        self._obs = None

    def reset(self, placement: np.ndarray) -> int:
        """Start a trial on ``placement``; the first decider's index (or the trial's end)."""
        self.sequencer = WorldSequencer(self.scenario, placement, 1, self.control_period, self.physics_dt,
                                        self.timeout)
        # The agents' decisions never draw (every choice is the caller's); their sensors may.
        self.agents = {robot.id: RobotAgent(self.scenario, robot.id, np.random.default_rng([self.seed, robot.id]),
                                            self.condition, learn=False,
                                            noise_rng=robot_noise(self.seed, robot.id, self.n_robots))
                       for robot in self.scenario.robots}
        self._final: dict[int, float] = {}
        return self._begin_tick(self.sequencer.begin())

    def _begin_tick(self, frame) -> int:
        """Run ticks until one has a decision (its first decider's index) or the trial ends."""
        while True:
            self._frame = frame
            self.now = frame.stamp_ns / 1e9 - self.sequencer.world.trial_start
            received = observation(frame)
            self._obs: dict[int, object] = {}
            self._outs: dict[int, StepOutput] = {}
            self._views: dict[int, object] = {}
            self._search: dict[int, bool] = {}
            self._deciders: list[tuple[int, tuple, float]] = []
            for rid in frame.active_ids:
                agent = self.agents[rid]
                obs = self._obs[rid] = agent.sense(received)
                out = self._outs[rid] = StepOutput()
                view = self._views[rid] = agent.begin_tick(obs, out)
                if view is None or agent.current is not None:
                    continue
                inputs = agent.decision_inputs(obs, view)
                self._search[rid] = agent.searches(inputs)
                episode, agent.pending = agent.pending, None
                if episode is not None or inputs[2].any():
                    self._deciders.append((rid, inputs, 0.0 if episode is None else episode.reward))
            if not frame.trial_running:
                return self._end_of_trial()
            if self._deciders:
                return self._deciders[0][0] - 1
            frame = self._end_tick()

    def _end_of_trial(self) -> int:
        for rid, agent in self.agents.items():
            episode = agent.closed_episode
            self._final[rid - 1] = 0.0 if episode is None else episode.reward
        record = self.sequencer.records[-1]
        self.now = record.completion_time
        return TRIAL_OVER if record.completed else TIMED_OUT

    def _end_tick(self):
        """Every robot's command for the tick, then the world's step; the next frame."""
        commands, requests = {}, {}
        for rid in self._frame.active_ids:
            out = self._outs[rid]
            view = self._views[rid]
            if view is not None:
                self.agents[rid].end_tick(self._obs[rid], view, out, self._search.get(rid, False))
            commands[rid] = (out.linear, out.angular)
            requests[rid] = out.gripper
        self.ticks += 1
        return self.sequencer.advance(commands, requests)

    def choose(self, choice: int) -> int:
        """Start the current decider's choice (``WAIT``: nothing); the next decider of this tick or a later one."""
        rid, inputs, _ = self._deciders.pop(0)
        if choice != WAIT:
            self.agents[rid].start_action(self._obs[rid], self._views[rid], inputs, int(ROLE_OF_ACTION[choice]),
                                          choice, self._outs[rid])
        if self._deciders:
            return self._deciders[0][0] - 1
        return self._begin_tick(self._end_tick())

    def decision(self, i: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Robot i's pending decision: the eq. 6 state (g, c, n(P2), n(S_P1), mu), the path actions' mask, its index."""
        inputs = self._deciders[0][1]
        singles, clusters, p2, s_p1, mu = inputs[8]
        return np.array([singles, clusters, p2, s_p1, int(mu)], dtype=np.int64), inputs[1], int(inputs[0])

    def reward(self, i: int) -> float:
        """Robot i's ended episode's reward at its decision (or at the trial's end), 0 when none."""
        if self._deciders and self._deciders[0][0] - 1 == i:
            return float(self._deciders[0][2])
        return float(self._final.get(i, 0.0))

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Robots (m, 2) and entities (n, 3: x, y, state), float32, as the last frame shows them."""
        robots = np.zeros((self.n_robots, 2), dtype=np.float32)
        for rid, (x, y, _) in self._frame.poses.items():
            robots[rid - 1] = (x, y)
        entities = np.zeros((self.n, 3), dtype=np.float32)
        for k, e in enumerate(sorted(self._frame.entities, key=lambda e: e.entity_id)[:self.n]):
            entities[k] = (e.x, e.y, e.state)
        return robots, entities


class raw_env(DecisionAECEnv):
    """The AEC environment (see the module docstring); ``env()`` wraps it in PettingZoo's order checks."""

    metadata = {"name": NAME, "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario="scenario_2", condition: str = "social", seed: int | None = None,
                 positions: bool = False, timeout: float = DEFAULT_TIMEOUT, fixed_placement: bool = True,
                 control_period: float = 0.25, physics_dt: float = 0.05, render_mode: str | None = None) -> None:
        resolved = resolve_scenario(NAME, scenario)
        task = PhysicalTask(resolved, resolve_condition(NAME, condition), check_positive(NAME, "timeout", timeout),
                            check_positive(NAME, "control_period", control_period),
                            check_positive(NAME, "physics_dt", physics_dt), 0 if seed is None else seed)
        super().__init__(NAME, resolved, task, seed, positions, fixed_placement, check_render_mode(NAME, render_mode))


def parallel_env(**kwargs) -> ParallelEnv:
    """The Parallel API: the same task, one decider per step (no-op turns for the rest)."""
    return TurnParallelEnv(raw_env(**kwargs))


def env(**kwargs) -> AECEnv:
    """The AEC environment with PettingZoo's order checks (``raw_env`` for the bare one)."""
    from pettingzoo.utils import wrappers
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
