"""Launch the foraging team from one parameter file: world_sim, the robots and, optionally, the recorder.

    ros2 launch social_foraging team.launch.py params_file:=<run>/team_params.yaml \\
        [robots_per_process:=0] [record:=true] [bag:=bags/<name>.mcap] [view:=8765]

The parameter file comes from ``social-foraging team --params-only --run-dir <run>`` (or
``python scripts/run_team.py --params-only``), which trains or finds the policy and writes the file.
The processes are the ones run_team starts (``social_foraging.team.placement``), with the same
namespaces and the same file, so their lockstep trials are run_team's. The domain is the user's
``ROS_DOMAIN_ID``. What run_team adds beyond this file: a free domain claimed for the run, the reaper
that ends every child if run_team dies, the kernels compiled once before the robots start, and the
per-trial report.
"""

import time
from pathlib import Path

import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from social_foraging.team.placement import recorder_process, robot_processes, view_process, world_process

PACKAGE = "social_foraging"


def _robot_ids(document: dict) -> list[int]:
    """The robots of a team parameter file: its ``/robot_<id>/robot`` sections."""
    return sorted(int(key.split("/")[1][len("robot_"):]) for key in document
                  if key.startswith("/robot_") and key.endswith("/robot"))


def _node(process, params_file: str) -> Node:
    """A launch_ros Node for one of the team's processes, with run_team's arguments for it."""
    return Node(package=PACKAGE, executable=process.executable, namespace=process.namespace,
                arguments=list(process.arguments), ros_arguments=process.ros_args(params_file, namespace=False),
                output="screen")


def _is_world(action) -> bool:
    return isinstance(action, Node) and action.node_executable == "world_sim"


def _team(context):
    params_file = LaunchConfiguration("params_file").perform(context)
    per_process = int(LaunchConfiguration("robots_per_process").perform(context))
    record = LaunchConfiguration("record").perform(context).lower() in ("true", "1", "yes")
    bag = LaunchConfiguration("bag").perform(context)
    view = LaunchConfiguration("view").perform(context)
    with open(params_file, encoding="utf-8") as handle:
        document = yaml.safe_load(handle)
    world = document["/world_sim"]["ros__parameters"]
    processes = []
    if record:
        topics = [t for t in world.get("recorder_topics", "").split(",") if t]
        bag = bag or str(Path("bags") / f"{Path(world['scenario_file']).stem}_{time.strftime('%Y%m%d-%H%M%S')}.mcap")
        processes.append(recorder_process(Path(bag), Path(world["scenario_file"]), topics))
    if view:
        processes.append(view_process(Path(world["scenario_file"]), int(view)))
    processes += robot_processes(_robot_ids(document), per_process)
    processes.append(world_process(recorder_waited_for=record))
    return [_node(process, params_file) for process in processes]


def generate_launch_description() -> LaunchDescription:
    """The launch arguments, then the team's nodes from the parameter file."""
    return LaunchDescription([
        DeclareLaunchArgument("params_file", description="the team's parameter file (team_params.yaml)"),
        DeclareLaunchArgument("robots_per_process", default_value="0",
                              description="robot nodes per process, sharing one DDS participant "
                                          "(0: run_team's choice by team size)"),
        DeclareLaunchArgument("record", default_value="true", description="start the recorder"),
        DeclareLaunchArgument("bag", default_value="", description="bag file (default bags/<scenario>_<time>.mcap)"),
        DeclareLaunchArgument("view", default_value="", description="port of the live Foxglove view ('' = none)"),
        OpaqueFunction(function=_team),
        # The run is over when world_sim exits: the robots end by themselves, the recorder on SIGINT
        # (it closes its bag), and with them the launch.
        RegisterEventHandler(OnProcessExit(target_action=_is_world,
                                           on_exit=[EmitEvent(event=Shutdown(reason="world_sim exited"))])),
    ])
