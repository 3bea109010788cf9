"""QoS profiles of the team's topics, named by what the topic is for.

Lockstep determinism needs every pose, command, tick and ack delivered (reliable, deep enough queues
that nothing of the current tick is overwritten). State that a late joiner must still see (the entity
list, trial events, decisions, markers) is transient-local.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# /clock: the usual ROS clock profile is best effort, depth 1; a reliable publisher serves it too
# (and serves recorders that ask for reliable). Depth 100, so a reliable reader that misses a sample
# can still have it re-sent after the next ticks were published (a recording keeps every tick).
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)

# /robot_N/pose: one message per tick per robot; robots in lockstep wait for every one of a tick.
POSE_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

# /robot_N/cmd_vel and /robot_N/gripper: the world counts them per tick, none may be lost; /world/commands,
# the commands the world applied, for the recorder, which keeps every one.
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

# /world/tick and /robot_N/step_ack: the lockstep handshake.
LOCKSTEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

# /world/entities: the latest snapshot is what matters; a node that joins late gets it at once.
LATEST_STATE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

# /world/trial, /robot_N/role, /robot_N/action: sparse event logs for people and the recorder.
EVENT_LOG = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)

# /world/markers: for RViz/Foxglove; reliable so RViz's default subscription matches, depth 1.
VISUALIZATION = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)

# /world/tick as a watcher (the view) reads it: best effort, so the world never waits for, nor resends
# to, a reader outside the handshake; a tick lost costs the watcher one frame, never the team.
WATCH = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)
