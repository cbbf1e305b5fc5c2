"""A live view: the recorder's channels streamed over Foxglove's WebSocket protocol (foxglove-sdk).

The same topics, types and frames as a bag (docs/recording.md), as ROS 2 messages (``ros2msg``
schemas, CDR payloads), so Foxglove shows a simulated drive as it shows a recorded one. The
simulation is paced to ``rate`` times real time so that a person can watch it.
"""

from __future__ import annotations

import time

from hybridtrack.bags.messages import TOPICS
from hybridtrack.errors import HybridtrackError

LATCH_EVERY = 2.0  # [s] of simulated time

class LiveSink:
    """Foxglove WebSocket server on ``host:port`` (port 0: any free port; see ``port``)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, rate: float | None = 1.0, server=None,
                 latched: tuple[str, ...] = (TOPICS.map, TOPICS.run)):
        self.host, self.port_wanted, self.rate, self.latched_topics = host, port, rate, latched
        self.server, self.own_server = server, server is None
        self.channels: dict = {}
        self.latched: dict[str, bytes] = {}
        self.next_latch = 0
        self.t0_wall = None

    def start(self) -> None:
        """Start the server now (before a drive, so a port in use is said at once)."""
        try:
            import foxglove
        except ImportError as exc:
            raise HybridtrackError("the live view needs foxglove-sdk: pip install 'hybridtrack[live]'") from exc
        self.foxglove = foxglove
        if self.server is None:
            try:
                self.server = foxglove.start_server(name="hybridtrack", host=self.host, port=self.port_wanted)
            except RuntimeError as exc:
                raise HybridtrackError(f"the live view cannot listen on {self.host}:{self.port_wanted} "
                                       f"({exc})") from exc

    def open(self, store) -> None:
        if getattr(self, "foxglove", None) is None or self.server is None:
            self.start()
        self.store = store
        self.t0_wall = None

    @property
    def port(self) -> int:
        return self.server.port

    def add(self, topic: str, msgtype: str) -> None:
        fg = self.foxglove
        text, _ = self.store.generate_msgdef(msgtype, ros_version=2)
        schema = fg.Schema(name=msgtype, encoding="ros2msg", data=text.encode())
        self.channels[topic] = fg.Channel(topic, schema=schema, message_encoding="cdr")

    def write(self, topic: str, ns: int, data: bytes) -> None:
        if self.rate:  # keep the simulation at ``rate`` x real time
            now = time.monotonic()
            if self.t0_wall is None:
                self.t0_wall = now - ns * 1e-9 / self.rate
            ahead = self.t0_wall + ns * 1e-9 / self.rate - now
            if ahead > 0.002:
                time.sleep(ahead)
        self.channels[topic].log(data, log_time=ns)
        if topic in self.latched_topics:  # sent once by the recorder: again every few seconds, for late viewers
            self.latched[topic] = data
        if ns >= self.next_latch:
            self.next_latch = ns + int(LATCH_EVERY * 1e9)
            for name, payload in self.latched.items():
                self.channels[name].log(payload, log_time=ns)

    def close(self) -> None:
        for channel in self.channels.values():
            channel.close()
        self.channels.clear()
        if self.own_server and self.server is not None:
            self.server.stop()
            self.server = None
