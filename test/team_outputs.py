"""What a team of agents does, tick by tick: for the tests that compare two ways of computing the same commands."""

from __future__ import annotations

from social_foraging.team.in_process import drive_team
from social_foraging.world.sequencer import WorldSequencer


def team_outputs(scenario, placement, agents: dict, trials: int, ticks: int | None) -> tuple[list, dict]:
    """Every robot's command, requests and records at every tick of ``trials`` trials (cut at ``ticks``; None: to
    their end), and each agent's tally of its last trial."""
    outputs = []
    drive_team(WorldSequencer(scenario, placement, trials), agents, ticks,
               observer=lambda frame, out: outputs.append(
                   [(rid, o.linear, o.angular, o.gripper, o.roles, o.actions) for rid, o in sorted(out.items())]))
    return outputs, {rid: vars(a.tally) for rid, a in agents.items()}
