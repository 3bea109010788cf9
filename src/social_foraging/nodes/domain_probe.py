"""Who is alive on a ROS domain of this host: a short discovery probe for the team run's domain claim.

    python -m social_foraging.nodes.domain_probe DOMAIN [SECONDS]

Joins the domain with a node of its own for up to SECONDS (default 3) and prints the other nodes it
discovered, one ``namespace/name`` per line, as soon as it finds any; exit code 0 either way.
"""

from __future__ import annotations

import sys
import time

PROBE_NODE = "social_foraging_domain_probe"


def nodes_on(domain: int, seconds: float) -> list[str]:
    """The nodes (other than the probe) discovered on ``domain`` within ``seconds`` (the first found)."""
    import rclpy
    from rclpy.node import Node
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = Node(PROBE_NODE, context=context, start_parameter_services=False)
        deadline = time.monotonic() + seconds
        found: set[str] = set()
        while time.monotonic() < deadline and not found:
            found = {f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()
                     if name != PROBE_NODE}
            time.sleep(0.05)
        node.destroy_node()
        return sorted(found)
    finally:
        rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    """Print the nodes alive on the domain given."""
    args = sys.argv[1:] if argv is None else argv
    for name in nodes_on(int(args[0]), float(args[1]) if len(args) > 1 else 3.0):
        print(name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
