"""A robot's behaviour without ROS: decisions through the core's learners, execution by a fixed
go-to-goal controller, and the whole team stepped in one process (``local_team``) for checks.

The ``robot`` node (``social_foraging.nodes.robot``) is the thin ROS adapter around ``agent``.
"""
