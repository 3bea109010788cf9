"""What both environments share: the agents, Gymnasium spaces, the action check and the observation's layout.

An agent's observation is a dict (PettingZoo's convention for action masks, as in its classic
environments): ``observation`` = the eq. 6 abstract state (g singles, c clusters, n(P2), n(S_P1) still
active, mu), ``action_mask`` = the choices available now (int8, one per action), and with
``positions=True`` also ``robots`` (m, 2) and ``entities`` (n, 3: x, y, state) in the map frame.

The action is one ``Discrete(9)`` choice: 0-7 the path actions of ``core.actions`` (the role is the
action's: 0-5 picker, 6-7 sweeper), 8 ``wait`` (only when nothing else is available: every target
taken or filtered out by eq. 9, or, in the Parallel API, while another agent decides).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from social_foraging.core.actions import ACTION_NAMES, N_ACTIONS
from social_foraging.core.scenario import Scenario
from social_foraging.envs.arguments import EnvArgumentError

WAIT = N_ACTIONS
N_CHOICES = N_ACTIONS + 1
CHOICE_NAMES = ACTION_NAMES + ("wait",)
WAIT_ONLY = np.zeros(N_CHOICES, dtype=np.int8)
WAIT_ONLY[WAIT] = 1
ENTITY_STATES = 4          # single, clustered, held (carried or pushed), delivered: the codes of both worlds


def agent_names(scenario: Scenario) -> list[str]:
    """``robot_1`` ... ``robot_m`` (the scenario's robot ids)."""
    return [f"robot_{robot.id}" for robot in scenario.robots]


def observation_space(scenario: Scenario, positions: bool) -> spaces.Dict:
    """The observation space of every agent (see the module docstring)."""
    n = scenario.entities.count
    parts = {
        "observation": spaces.MultiDiscrete([n + 1, n // 2 + 1, scenario.count_of_type("P2") + 1,
                                             scenario.count_of_type("S_P1") + 1, 2]),
        "action_mask": spaces.Box(0, 1, (N_CHOICES,), dtype=np.int8),
    }
    if positions:
        f = scenario.field
        half = np.array([f.width / 2.0, f.height / 2.0], dtype=np.float32)
        parts["robots"] = spaces.Box(np.tile(-half, (scenario.n_robots, 1)), np.tile(half, (scenario.n_robots, 1)),
                                     dtype=np.float32)
        low = np.tile(np.append(-half, 0.0).astype(np.float32), (n, 1))
        high = np.tile(np.append(half, ENTITY_STATES - 1).astype(np.float32), (n, 1))
        parts["entities"] = spaces.Box(low, high, dtype=np.float32)
    return spaces.Dict(parts)


def action_space() -> spaces.Discrete:
    """The action space of every agent (see the module docstring)."""
    return spaces.Discrete(N_CHOICES)


def _all_choice_masks() -> dict[bytes, np.ndarray]:
    masks = {}
    for bits in range(1 << N_ACTIONS):
        actions = np.array([(bits >> a) & 1 for a in range(N_ACTIONS)], dtype=np.bool_)
        masks[actions.tobytes()] = np.append(actions, not actions.any()).astype(np.int8)
    return masks


_CHOICE_MASKS = _all_choice_masks()     # every one of the 256 path-action masks, looked up instead of built


def choice_mask(action_mask: np.ndarray) -> np.ndarray:
    """A new int8 mask over the 9 choices from the 8 path actions' bool mask: wait only when nothing else is."""
    return _CHOICE_MASKS[action_mask.tobytes()].copy()


def check_action(env_name: str, agent: str, action, mask: np.ndarray) -> int:
    """The action as an int when ``mask`` allows it; else one clear error naming the agent and what is available."""
    try:
        choice = int(action)
    except (TypeError, ValueError):
        raise EnvArgumentError(env_name, agent, f"action must be an integer 0-{N_CHOICES - 1}, got {action!r}") from None
    if choice != action or not 0 <= choice < N_CHOICES:
        raise EnvArgumentError(env_name, agent, f"action must be an integer 0-{N_CHOICES - 1}, got {action!r}")
    if not mask[choice]:
        available = ", ".join(f"{a} {CHOICE_NAMES[a]}" for a in np.flatnonzero(mask))
        raise EnvArgumentError(env_name, agent, f"action {choice} ({CHOICE_NAMES[choice]}) is not available now "
                               f"(action_mask allows: {available})")
    return choice
