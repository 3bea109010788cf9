"""Watching the team: one scene, built from the team's messages, drawn three ways.

``scene`` folds the messages (live ones from rclpy, or decoded from a bag) into a ``TeamState`` and
builds a ``Scene`` from it: plain shapes with colours and labels, no ROS and no sockets. ``foxglove_scene``
turns a scene into a ``foxglove.SceneUpdate`` and ``server`` serves it on a Foxglove WebSocket server (the
live view node ``nodes/view.py`` and the bag's replay both use it); ``video`` draws the same scene with
matplotlib into an MP4 or a GIF; ``nodes/markers.py`` turns it into a ``visualization_msgs/MarkerArray``.
"""
