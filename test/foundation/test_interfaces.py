"""The custom messages exist, serialize, and cross a process boundary over real DDS, field for field."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from message_samples import message_class, message_names, sample

HERE = pathlib.Path(__file__).resolve().parent
DOMAIN_ID = 61
EXPECTED = {"Entity", "EntityArray", "RoleState", "ActionState", "TrialEvent", "GripperCommand", "StepAck",
            "WorldTick", "TeamCommands"}


def test_every_issue_message_is_defined():
    assert EXPECTED <= set(message_names())


def test_the_ack_carries_the_ticks_commands_bound_to_robot_and_tick():
    # Issue 11: in lockstep the world applies only what the ack carries, not cmd_vel/gripper traffic.
    cls = message_class("StepAck")
    fields = cls.get_fields_and_field_types()
    assert fields["robot_id"] == "uint32" and fields["tick"] == "uint64"
    assert fields["linear"] == fields["angular"] == "double"
    assert fields["gripper"] == "sequence<social_foraging_interfaces/GripperCommand>"
    assert not {"cmd_vel_count", "gripper_count"} & set(fields)


@pytest.mark.parametrize("name", message_names())
def test_serialization_round_trip(name):
    cls = message_class(name)
    original = sample(cls, seed=5)
    assert original != cls(), "the sample must differ from the default message"
    restored = deserialize_message(serialize_message(original), cls)
    assert restored == original
    assert restored != sample(cls, seed=6)


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_every_message_crosses_processes_over_dds():
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    peer = subprocess.Popen([sys.executable, str(HERE / "dds_sample_publisher.py"), "9"], env=env,
                            start_new_session=True)
    context = rclpy.Context()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    received = {}
    try:
        node = Node("foundation_sample_receiver", context=context)
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for name in message_names():
            node.create_subscription(message_class(name), f"/foundation/{name}",
                                     lambda msg, name=name: received.setdefault(name, msg), qos)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 45.0
        while len(received) < len(message_names()) and time.monotonic() < deadline:
            assert peer.poll() is None, "the publisher process died"
            executor.spin_once(timeout_sec=0.1)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        os.killpg(peer.pid, signal.SIGTERM)
        peer.wait(timeout=10)
    assert set(received) == set(message_names())
    for name, msg in received.items():
        assert msg == sample(message_class(name), 9), name
