"""The team's Foxglove WebSocket server: the scene, the role, action and trial records, the sim clock.

Channels (log times in sim time, and the server's time is the sim clock, so Foxglove's timeline and
plots run in sim time):

- ``/scene``: ``foxglove.SceneUpdate`` (protobuf), the whole scene each time (``view.scene``);
- ``/robot_<id>/role``, ``/robot_<id>/action``: JSON (``view.records``) per robot, for Plot panels;
- ``/world/trial``: JSON trial events.

Open it in the Foxglove app or web page with "Open connection" and ``ws://localhost:<port>``. The live
view node (``nodes/view.py``) and the bag's replay (``view.bag_source``) both serve through it.
"""

from __future__ import annotations

import foxglove
from foxglove.channels import SceneUpdateChannel
from foxglove.websocket import Capability

from social_foraging.errors import InputError
from social_foraging.view.foxglove_scene import scene_update
from social_foraging.view.port import HOST
from social_foraging.view.records import ACTION_SCHEMA, ROLE_SCHEMA, TRIAL_SCHEMA, action_record, role_record, trial_record
from social_foraging.view.scene import Scene, stamp_of

SCENE_TOPIC = "/scene"


class ViewServer:
    """A Foxglove WebSocket server on ``HOST:port`` with the team's channels (see the module docstring)."""

    def __init__(self, port: int, robot_ids, name: str = "social_foraging", source: str = "command line",
                 option: str = "--view") -> None:
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=HOST, port=port, capabilities=[Capability.Time],
                                                context=self.context)
        except RuntimeError as exc:          # the SDK's FoxgloveError: a port taken since it was checked
            raise InputError(source, option, f"port {port} on {HOST}: {exc}") from None
        self.scene = SceneUpdateChannel(SCENE_TOPIC, context=self.context)
        self.roles = {int(r): foxglove.Channel(f"/robot_{r}/role", schema=ROLE_SCHEMA, context=self.context)
                      for r in robot_ids}
        self.actions = {int(r): foxglove.Channel(f"/robot_{r}/action", schema=ACTION_SCHEMA, context=self.context)
                        for r in robot_ids}
        self.trial = foxglove.Channel("/world/trial", schema=TRIAL_SCHEMA, context=self.context)
        self.last_time_ns = -1

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self.server.port

    def wants_scene(self) -> bool:
        """Whether a client subscribes to the scene (nothing is built for no one)."""
        return self.scene.has_sinks()

    def publish_scene(self, scene: Scene) -> None:
        """Send a scene, stamped with its sim time, and move the server's clock there."""
        self.scene.log(scene_update(scene), log_time=scene.stamp_ns)
        self._time(scene.stamp_ns)

    def publish_role(self, role) -> None:
        """Send a RoleState on its robot's channel."""
        channel = self.roles.get(int(role.robot_id))
        if channel is not None:
            channel.log(role_record(role), log_time=stamp_of(role.header))

    def publish_action(self, action) -> None:
        """Send an ActionState on its robot's channel."""
        channel = self.actions.get(int(action.robot_id))
        if channel is not None:
            channel.log(action_record(action), log_time=stamp_of(action.header))

    def publish_trial(self, event) -> None:
        """Send a TrialEvent."""
        self.trial.log(trial_record(event), log_time=stamp_of(event.header))

    def _time(self, stamp_ns: int) -> None:
        if stamp_ns > self.last_time_ns:
            self.last_time_ns = stamp_ns
            self.server.broadcast_time(stamp_ns)

    def restart(self) -> None:
        """Tell the clients that the data starts again (a replay's loop): they drop what they hold."""
        self.server.clear_session()
        self.last_time_ns = -1

    def close(self) -> None:
        """Stop the server (clients see the connection close)."""
        self.server.stop()
