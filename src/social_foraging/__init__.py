"""social_foraging: socially augmented hierarchical Q-learning for decentralized multi-robot foraging.

Layout: ``core`` (pure numpy learning core), ``world`` (pymunk physics, no ROS),
``bag`` (MCAP recording and reading), ``nodes`` (thin rclpy nodes), ``experiments``
(the paper's Monte Carlo study, figures and report).
"""

__version__ = "0.1.0"
