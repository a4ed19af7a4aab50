"""MCAP writing: one channel per topic, protobuf-encoded, with the contract's FileDescriptorSet as the
schema of every message (registered once per message type), chunked and zstd-compressed.

Publish time is the sim time. Log time is the sim time too where the run's clock is sim time (in
process, lockstep), so that a 20 s flight spans 20 s in Foxglove; in a real-time run it is the time
the recorder received the message.
"""
import json

from aresim.messages.types import file_descriptor_set, type_for_key

from . import foxglove
from .mcap_out import McapWriter


_FDS = []


def _contract_fds():
    if not _FDS:
        _FDS.append(file_descriptor_set())
    return _FDS[0]


class McapRecorder:
    """Append encoded messages to an MCAP file, registering schemas and channels on first use."""

    def __init__(self, path, metadata=None, attachments=(), chunk_size=1 << 20, flush_new_channels=False,
                 earth=None):
        self._f = open(path, "wb")
        self._flush_new_channels = flush_new_channels
        self._w = McapWriter(self._f, chunk_size=chunk_size)
        self._w.start(profile="", library="aresim")
        self._schemas = {}
        self._channels = {}
        self.count = {}
        self._site = None
        self._tf_seq = 0  # the transforms' own sequence: one by one, as every channel's (scan.py counts losses by it)
        if earth is not None:  # the vehicle states also as foxglove.FrameTransform, at its rate (foxglove.py)
            self._site = foxglove.SiteTransform(earth)
        if metadata:
            self._w.add_metadata("aresim.run", {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in metadata.items()})
        for name, data in attachments:
            self._w.add_attachment(create_time=0, log_time=0, name=name, media_type="application/toml", data=data)

    def channel(self, key):
        ch = self._channels.get(key)
        if ch is None:
            mt = type_for_key(key)
            if mt is None:
                raise KeyError(f"no message type for topic {key}")
            ch = self.register(key, mt.name)
        return ch

    def register(self, key, schema_name, fds=None):
        """Register a protobuf channel (``fds``: its FileDescriptorSet, default the contract's)."""
        if schema_name not in self._schemas:
            self._schemas[schema_name] = self._w.register_schema(
                name=schema_name, encoding="protobuf", data=fds if fds is not None else _contract_fds())
        if key not in self._channels:
            self._channels[key] = self._w.register_channel(topic=key, message_encoding="protobuf",
                                                           schema_id=self._schemas[schema_name])
            self.count[key] = 0
        return self._channels[key]

    def write(self, key, payload, log_time_ns, publish_time_ns, sequence=0, state=None):
        """Append a message. ``state``: the decoded vehicle state (dict or protobuf), for its transform
        (written when the recorder was given the run's Earth and the transform is due)."""
        ch = self._channels.get(key)
        new = ch is None
        if new:
            ch = self.channel(key)
        self._w.add_message(ch, int(log_time_ns), payload if type(payload) is bytes else bytes(payload),
                            int(publish_time_ns), int(sequence) & 0xFFFFFFFF)
        self.count[key] += 1
        if state is not None and self._site is not None and self._site.due(
                state["t_s"] if type(state) is dict else state.t_s):
            self._write_transform(log_time_ns, publish_time_ns, state)
        if new and self._flush_new_channels:
            # A channel's first chunk carries its schema and channel records: put it on disk at once,
            # so that a file cut short by a crash still declares every channel it holds messages of.
            self.flush()

    def _write_transform(self, log_time_ns, publish_time_ns, state):
        ch = self._channels.get(foxglove.TOPIC)
        if ch is None:
            ch = self.register(foxglove.TOPIC, foxglove.SCHEMA, foxglove.schema_bytes())
        self._w.add_message(ch, int(log_time_ns), self._site.payload(publish_time_ns, state),
                            int(publish_time_ns), self._tf_seq & 0xFFFFFFFF)
        self._tf_seq += 1
        self.count[foxglove.TOPIC] += 1

    def add_metadata(self, name, data):
        """A further metadata record (string values), e.g. statistics written before close()."""
        self._w.add_metadata(name, {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in data.items()})

    def flush(self):
        """End the chunk in progress and push everything to the OS (what a SIGKILL cannot take away)."""
        if self._f is not None:
            self._w.flush()

    def close(self):
        if self._f is not None:
            self._w.finish()
            self._f.close()
            self._f = None

    def abandon(self):
        """Close the file without finishing it (no summary: it reads as cut short, which it is)."""
        if self._f is not None:
            self._f.close()
            self._f = None
