"""A Foxglove WebSocket client for the tests: the ``websockets`` package speaking Foxglove's WebSocket
protocol v1 (the one Foxglove's app speaks), with protobuf messages decoded from the advertised descriptors.

The protocol was named ``foxglove.websocket.v1``; foxglove-sdk's server accepts it only under its new
name ``foxglove.sdk.v1`` (the same messages), so the client offers both and the server picks."""

from __future__ import annotations

import base64
import json
import struct
import time

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA, TIME = 1, 2


def protobuf_class(channel: dict):
    """The message class of a protobuf channel, built from its advertised FileDescriptorSet."""
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for proto in files.file:
        pool.Add(proto)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


class FoxgloveClient:
    """One connection: the server's info, its channels, and the messages of the channels subscribed."""

    def __init__(self, port: int, deadline: float = 60.0) -> None:
        end = time.monotonic() + deadline
        while True:
            try:
                self.socket = connect(f"ws://127.0.0.1:{port}", subprotocols=list(SUBPROTOCOLS), open_timeout=5,
                                      legacy=True)   # one connection, not the reconnecting iterator
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.2)
        assert self.socket.subprotocol in SUBPROTOCOLS
        self.server_info: dict | None = None
        self.channels: dict[str, dict] = {}
        self.subscriptions: dict[int, dict] = {}
        self.times: list[int] = []
        self.backlog: list[tuple[str, int, bytes]] = []   # messages one call did not accept, for the next

    def _receive(self, timeout: float):
        data = self.socket.recv(timeout=timeout)
        if isinstance(data, str):
            message = json.loads(data)
            if message["op"] == "serverInfo":
                self.server_info = message
            elif message["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in message["channels"]})
            elif message["op"] == "unadvertise":
                self.channels = {t: c for t, c in self.channels.items() if c["id"] not in message["channelIds"]}
            return None
        if data[0] == TIME:
            self.times.append(struct.unpack_from("<Q", data, 1)[0])
            return None
        if data[0] == MESSAGE_DATA:
            subscription, log_time = struct.unpack_from("<IQ", data, 1)
            return subscription, log_time, bytes(data[13:])
        return None

    def wait_for_channels(self, topics, deadline: float = 30.0) -> dict[str, dict]:
        """The advertised channels, once every topic of ``topics`` is among them."""
        end = time.monotonic() + deadline
        while not set(topics) <= set(self.channels):
            if time.monotonic() > end:
                raise AssertionError(f"channels {sorted(set(topics) - set(self.channels))} not advertised: "
                                     f"{sorted(self.channels)}")
            try:
                self._receive(timeout=1.0)
            except TimeoutError:
                continue
        return self.channels

    def subscribe(self, topic: str) -> int:
        """Subscribe to a channel; the subscription's id."""
        sid = len(self.subscriptions) + 1
        channel = self.channels[topic]
        self.subscriptions[sid] = channel
        self.socket.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": channel["id"]}]}))
        return sid

    def messages(self, count: int, deadline: float = 60.0, accept=lambda topic, log_time, payload: True):
        """The next ``count`` messages (topic, log time ns, payload) of the subscribed channels that ``accept``."""
        found, kept = [], []
        for message in self.backlog:
            (found if len(found) < count and accept(*message) else kept).append(message)
        self.backlog = kept
        end = time.monotonic() + deadline
        while len(found) < count:
            if time.monotonic() > end:
                raise AssertionError(f"{len(found)} of {count} messages within {deadline} s")
            try:
                received = self._receive(timeout=1.0)
            except TimeoutError:
                continue
            if received is not None:
                sid, log_time, payload = received
                topic = self.subscriptions[sid]["topic"]
                if accept(topic, log_time, payload):
                    found.append((topic, log_time, payload))
                else:
                    self.backlog.append((topic, log_time, payload))
        return found

    def close(self) -> None:
        """Close the connection."""
        self.socket.close()
