"""Peer process: publishes one sample of every custom message over DDS until it is terminated."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from message_samples import message_class, message_names, sample

# Late-joining subscribers must still get the sample: reliable and transient-local.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class SamplePublisher(Node):
    """Publishes ``sample(Type, seed)`` once on ``/foundation/<Type>`` for every message type."""

    def __init__(self, seed: int) -> None:
        super().__init__("foundation_sample_publisher")
        self._publishers = []
        for name in message_names():
            cls = message_class(name)
            pub = self.create_publisher(cls, f"/foundation/{name}", LATCHED)
            pub.publish(sample(cls, seed))
            self._publishers.append(pub)


def main() -> None:
    rclpy.init()
    node = SamplePublisher(int(sys.argv[1]))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
