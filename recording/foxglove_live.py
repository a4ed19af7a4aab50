"""Live Foxglove: the aresim topics served over Foxglove's WebSocket protocol (foxglove.sdk.v1)
by the maintained foxglove-sdk server, with the same schemas and payloads as the MCAP channels (the
contract's protobuf FileDescriptorSet; the wire bytes as published, never re-encoded) and the
vehicle's ``foxglove.FrameTransform`` (``foxglove.SiteTransform``) computed from the states at its rate, so the
shipped layout (``aresim/data/foxglove-layout.json``) works live as on a recording.

The server binds 127.0.0.1 unless told otherwise; another address must be asked for by name
(``--foxglove-bind``), since the stream is not authenticated.
"""
import time

from aresim.messages.types import ALL, file_descriptor_set, type_for_key

from . import foxglove as fx
from .vehicle_scene import vehicle_numbers

DEFAULT_PORT = 8765
LOOPBACK = "127.0.0.1"
BACKLOG = 1 << 16  # messages queued per client
LINGER_S = 0.3
LAYOUT_FILE = "foxglove-layout.json"


def layout_path():
    from aresim.vehicle import DEFAULT_VEHICLE
    return DEFAULT_VEHICLE.parent / LAYOUT_FILE


def check_bind(host, port):
    """ValueError naming the option for a port out of range or an address that is not an IPv4/IPv6
    literal or localhost."""
    import ipaddress
    if not (0 <= int(port) <= 65535):
        raise ValueError(f"--foxglove: port must be in 0..65535, got {port}")
    if host != "localhost":
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise ValueError(f"--foxglove-bind: not an IP address: {host!r}") from None


class FoxgloveServer:
    """A foxglove-sdk WebSocket server with one channel per aresim topic and the vehicle transform.
    ``publish(topic, payload, t_ns)``. The contract's topics and ``topics`` (a run's status keys) are
    advertised from the start; another topic gets its channel on first use, and a client subscribes
    only once it sees the channel, so that first message (and a node's pre-flight statuses) would
    not reach it."""

    def __init__(self, host=LOOPBACK, port=DEFAULT_PORT, earth=None, name="aresim", topics=()):
        import foxglove
        check_bind(host, port)
        self._fg = foxglove
        self._fds = file_descriptor_set()
        self._channels = {}
        self._site = fx.SiteTransform(earth if earth is not None else vehicle_numbers())
        # a lockstep run sends thousands of messages a second: a backlog of a few seconds' worth per
        # client, so that a client that reads in bursts loses none (the default drops past 1,024)
        self.server = foxglove.start_server(name=name, host=host, port=int(port), message_backlog_size=BACKLOG)
        self.port = self.server.port
        self.host = host
        self.sent = {}
        for mt in ALL:  # advertised from the start: a client sees the whole contract before data flow
            self._channel(mt.key)
        self._channel(fx.TOPIC)
        for topic in topics:
            self._channel(topic)

    def _channel(self, topic):
        ch = self._channels.get(topic)
        if ch is None:
            if topic == fx.TOPIC:
                schema = self._fg.Schema(name=fx.SCHEMA, encoding="protobuf", data=fx.schema_bytes())
            else:
                mt = type_for_key(topic)
                if mt is None:
                    return None
                schema = self._fg.Schema(name=mt.name, encoding="protobuf", data=self._fds)
            ch = self._channels[topic] = self._fg.Channel(topic, message_encoding="protobuf", schema=schema)
        return ch

    def publish(self, topic, payload, t_ns, state=None):
        """Send one message (the wire bytes) at log time t_ns; a vehicle state also as the transform
        when one is due (``state``: its decoded dict, or None to decode it here)."""
        ch = self._channel(topic)
        if ch is None:
            return
        ch.log(payload, log_time=int(t_ns))
        self.sent[topic] = self.sent.get(topic, 0) + 1
        if topic == "ares/vehicle/state":
            if state is None:
                from aresim.messages.types import decode
                state = decode(type_for_key(topic), payload, topic)
            if not self._site.due(state["t_s"] if type(state) is dict else state.t_s):
                return
            self._channel(fx.TOPIC).log(self._site.payload(t_ns, state), log_time=int(t_ns))
            self.sent[fx.TOPIC] = self.sent.get(fx.TOPIC, 0) + 1

    def url(self):
        return f"ws://{self.host}:{self.port}"

    def close(self):
        time.sleep(LINGER_S)  # what the clients' queues still hold goes out before the server stops
        self.server.stop()
