"""Thin rclpy nodes: translate messages to core types, call the core, translate back."""
