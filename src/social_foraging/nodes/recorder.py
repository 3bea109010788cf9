"""Recorder node: every topic of the team (or a list) into one rosbag2-compatible MCAP file.

Run::

    python -m social_foraging.nodes.recorder --ros-args -p use_sim_time:=true \\
        -p bag_path:=bags/run.mcap [-p topics:=[/clock,/world/trial]] [-p scenario_path:=FILE]

Like ``ros2 bag record -a`` it discovers topics while it runs (hidden topics excluded), and
subscribes to each with serialized (raw) callbacks and the QoS that matches all its publishers;
it is spun by a loop that takes each message with its publisher's gid (``social_foraging.nodes.raw_take``).

Parameters: ``bag_path`` (default ``bags/recording_<UTC time>.mcap``; an existing file is never
overwritten), ``topics`` (default: all), ``scenario_path`` (stored in the bag for the analysis's
field map), ``discovery_period_s`` (0.2), ``chunk_size`` (bytes, 768 KiB), ``max_chunk_age_s``
(1.0), ``qos_depth`` (subscription queue per topic, 1000), ``compression`` (none | zstd | lz4),
``gather_period_s`` (0.02: wall s the spinner lets messages gather before each wait, so that one
wake-up takes many; the queues hold ``qos_depth`` messages per topic, far more than that at the team's
rates).

Times written per message (nanoseconds):
- log time = receive time on this node's clock: sim time (the last /clock) with
  ``use_sim_time:=true``, system time otherwise. This is the time ``ros2 bag play`` replays by.
- publish time = send time: the DDS source timestamp of the sample, which is the publisher's
  *system* clock (as rosbag2 records ``send_timestamp``), not sim time.
- sequence = the publisher's publication sequence number (mod 2**32).

Loss: per topic, the messages received and those missed (gaps in each publisher's sequence numbers,
``social_foraging.bag.loss``) go into a ``social_foraging.loss`` metadata record with each finished
trial's record, and the totals into one more at the close.

SIGINT/SIGTERM or a ROS shutdown close the file cleanly (rosbag2 metadata and summary); a SIGKILL
loses at most the chunk being filled (chunks close at ``chunk_size`` bytes or after
``max_chunk_age_s`` seconds), and ``scripts/repair_bag.py`` turns what is left into a whole bag.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from social_foraging.bag.definitions import (
    DefinitionNotFound,
    message_definition,
    type_description_hash,
)
from social_foraging.bag.loss import LossLedger
from social_foraging.bag.recording import (
    TRIAL_EVENT_TYPE,
    TrialTracker,
    adapt_request_to_offers,
    topics_to_record,
)
from social_foraging.bag.rosbag2_yaml import (
    DURABILITY_NAMES,
    HISTORY_NAMES,
    LIVELINESS_NAMES,
    RELIABILITY_NAMES,
    QosProfile,
)
from social_foraging.bag.writer import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_MAX_CHUNK_AGE_S,
    SCENARIO_METADATA_NAME,
    BagWriter,
    TopicInfo,
)
from social_foraging.errors import InputError, run_cli
from social_foraging.nodes.lean_node import LeanNode
from social_foraging.nodes.raw_take import TakingSpinner
from social_foraging.nodes.spin import init_rclpy
from social_foraging.shutdown import bounded_teardown

_SEQUENCE_MODULUS = 1 << 32
DEFAULT_GATHER_PERIOD_S = 0.02


def offered_qos(endpoint: TopicEndpointInfo) -> QosProfile:
    """An rclpy publisher endpoint's QoS in rosbag2's naming."""
    qos = endpoint.qos_profile
    return QosProfile(
        history=HISTORY_NAMES.get(int(qos.history), "unknown"),
        depth=int(qos.depth),
        reliability=RELIABILITY_NAMES.get(int(qos.reliability), "unknown"),
        durability=DURABILITY_NAMES.get(int(qos.durability), "unknown"),
        deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=LIVELINESS_NAMES.get(int(qos.liveliness), "unknown"),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def default_bag_path() -> Path:
    """``bags/recording_<UTC date-time>.mcap`` under the working directory."""
    return Path("bags") / time.strftime("recording_%Y_%m_%d-%H_%M_%S.mcap", time.gmtime())


class Recorder(LeanNode):
    """Subscribes raw to the selected topics and writes every message to a BagWriter."""

    def __init__(self) -> None:
        super().__init__("recorder")
        string_array = ParameterDescriptor(type=ParameterType.PARAMETER_STRING_ARRAY)
        self.declare_parameter("bag_path", "")
        self.declare_parameter("topics", [""], string_array)
        self.declare_parameter("scenario_path", "")
        self.declare_parameter("discovery_period_s", 0.2)
        self.declare_parameter("chunk_size", DEFAULT_CHUNK_SIZE)
        self.declare_parameter("max_chunk_age_s", DEFAULT_MAX_CHUNK_AGE_S)
        self.declare_parameter("qos_depth", 1000)
        self.declare_parameter("compression", "none")
        self.declare_parameter("gather_period_s", DEFAULT_GATHER_PERIOD_S)
        self.gather_period_s = float(self.get_parameter("gather_period_s").value)
        if not 0.0 <= self.gather_period_s <= 1.0:
            raise InputError("recorder parameters", "gather_period_s",
                             f"must be in [0, 1] s, got {self.gather_period_s!r}")
        bag_path = self.get_parameter("bag_path").value or str(default_bag_path())
        self._requested = [name for name in self.get_parameter("topics").value if name]
        self._depth = int(self.get_parameter("qos_depth").value)
        scenario_path = self.get_parameter("scenario_path").value
        scenario_text = _read_scenario(Path(scenario_path)) if scenario_path else None
        self._writer = BagWriter.create(
            bag_path,
            chunk_size=int(self.get_parameter("chunk_size").value),
            max_chunk_age_s=float(self.get_parameter("max_chunk_age_s").value),
            compression=str(self.get_parameter("compression").value),
        )
        if scenario_text is not None:
            # Stored verbatim so the analysis can draw the field without the original file.
            self._writer.write_metadata(SCENARIO_METADATA_NAME,
                                        {"path": scenario_path, "yaml": scenario_text})
        self._subscriptions_by_topic = {}
        self._unrecordable: set[str] = set()
        self._trials: TrialTracker | None = None
        self._loss = LossLedger()
        # Read through the clock's handle: Clock.now() builds a Time object per message, a tenth of the
        # recorder's CPU in a 20-robot team (docs/benchmarks.md). The clock lives as long as the node.
        self._clock_handle = self.get_clock().handle
        # Wall-clock timers: discovery and chunk ageing must run before any /clock arrives.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = float(self.get_parameter("discovery_period_s").value)
        self.create_timer(period, self._discover, clock=steady)
        self.create_timer(0.25, self._writer.flush_if_stale, clock=steady)
        self.get_logger().info(f"recording to {self._writer.path}")
        self._discover()

    def _discover(self) -> None:
        available = self.get_topic_names_and_types()
        chosen, ambiguous = topics_to_record(
            available, self._requested,
            list(self._subscriptions_by_topic) + list(self._unrecordable))
        for name in ambiguous:
            self.get_logger().warning(f"{name}: several types on one topic; not recorded")
            self._unrecordable.add(name)
        for name, type_name in chosen:
            self._subscribe(name, type_name)

    def _subscribe(self, name: str, type_name: str) -> None:
        publishers = self.get_publishers_info_by_topic(name)
        if not publishers:
            return  # subscribers only, nothing to record yet
        try:
            definition = message_definition(type_name)
            message_type = _import_message_type(type_name)
        except (DefinitionNotFound, ImportError, ValueError) as exc:
            self.get_logger().warning(f"{name}: type {type_name} not installed ({exc}); skipped")
            self._unrecordable.add(name)
            return
        offers = [offered_qos(endpoint) for endpoint in publishers]
        type_hash = str(publishers[0].topic_type_hash) or type_description_hash(type_name)
        self._writer.add_topic(TopicInfo(name, type_name, tuple(offers), type_hash), definition)
        self._loss.add_topic(name)
        if type_name == TRIAL_EVENT_TYPE:
            self._trials = TrialTracker(definition)
        requested = adapt_request_to_offers(offers)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self._depth,
            reliability=ReliabilityPolicy.RELIABLE if requested.reliable
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if requested.transient_local
            else DurabilityPolicy.VOLATILE,
        )
        is_trial_topic = type_name == TRIAL_EVENT_TYPE

        def on_message(data: bytes, info: dict) -> None:
            self._write(name, data, info, is_trial_topic)

        self._subscriptions_by_topic[name] = self.create_subscription(
            message_type, name, on_message, qos, raw=True)
        self.get_logger().info(f"recording {name} [{type_name}]")

    def _write(self, topic: str, data: bytes, info: dict, is_trial_topic: bool) -> None:
        sequence = int(info.get("publication_sequence_number") or 0)
        self._writer.write(
            topic, data,
            log_time_ns=self._clock_handle.get_now().nanoseconds,
            publish_time_ns=int(info.get("source_timestamp") or 0),
            sequence=sequence % _SEQUENCE_MODULUS,
        )
        self._loss.on_message(topic, info["publisher_gid"], sequence)
        if is_trial_topic and self._trials is not None:
            trial = self._trials.on_event(data)
            if trial is not None:
                self._writer.write_trial(trial, self._loss)

    def close(self) -> None:
        """Finish the bag (loss totals, rosbag2 metadata record, summary); report the per-topic counts."""
        self._writer.close(loss=self._loss)
        counts = ", ".join(f"{t.name}: {t.message_count}" for t in self._writer.topics.values())
        # The ROS context may already be shut down here, so no node logger (it publishes /rosout).
        print(f"recorder: closed {self._writer.path} ({counts})", file=sys.stderr, flush=True)


def _read_scenario(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(str(path), "scenario_path", exc.strerror or str(exc)) from None


def _import_message_type(type_name: str):
    package, namespace, name = type_name.split("/")
    module = importlib.import_module(f"{package}.{namespace}")
    return getattr(module, name)


def main() -> int:
    """Entry point: record until SIGINT/SIGTERM or ROS shutdown, then close the file."""
    # A KeyboardInterrupt inside a write could leave a message counted in the bag's statistics but not in its
    # chunk: once the recorder serves, a stop signal ends the spinner after the takes at hand.
    init_rclpy(sys.argv)
    recorder = None
    try:
        recorder = Recorder()
        try:
            TakingSpinner(recorder, gather_s=recorder.gather_period_s).spin()
        except ExternalShutdownException:
            pass
    finally:
        if recorder is not None:
            recorder.close()
        with bounded_teardown(0):
            if recorder is not None:
                recorder.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()
    return 0


if __name__ == "__main__":
    run_cli(main)
