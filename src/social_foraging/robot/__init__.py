"""A robot's behaviour without ROS: decisions through the core's learners, execution by a fixed
go-to-goal controller (the whole team stepped in one process is ``team.in_process``).

The ``robot`` node (``social_foraging.nodes.robot``) is the thin ROS adapter around ``agent``.
"""
