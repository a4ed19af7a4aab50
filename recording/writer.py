"""MCAP writing: one channel per topic with its JSON Schema registered once, chunked and compressed.

Log time is the wall-clock time the message was received (or produced, in process); publish time is
the sim time, as the recorder issue asks, so tools can order by either.
"""
import json

from mcap.writer import CompressionType, Writer

from messages.types import type_for_key


class McapRecorder:
    """Append encoded messages to an MCAP file, registering schemas and channels on first use."""

    def __init__(self, path, metadata=None, attachments=(), chunk_size=1 << 20, flush_new_channels=False):
        self._f = open(path, "wb")
        self._flush_new_channels = flush_new_channels
        self._w = Writer(self._f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="aresim")
        self._schemas = {}
        self._channels = {}
        self.count = {}
        if metadata:
            self._w.add_metadata("aresim.run", {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in metadata.items()})
        for name, data in attachments:
            self._w.add_attachment(create_time=0, log_time=0, name=name, media_type="application/toml", data=data)

    def channel(self, key):
        if key not in self._channels:
            mt = type_for_key(key)
            if mt is None:
                raise KeyError(f"no message type for topic {key}")
            if mt.name not in self._schemas:
                self._schemas[mt.name] = self._w.register_schema(name=mt.name, encoding="jsonschema",
                                                                 data=mt.schema_bytes())
            self._channels[key] = self._w.register_channel(topic=key, message_encoding="json",
                                                           schema_id=self._schemas[mt.name])
            self.count[key] = 0
        return self._channels[key]

    def write(self, key, payload, log_time_ns, publish_time_ns, sequence=0):
        new = key not in self._channels
        ch = self.channel(key)
        self._w.add_message(channel_id=ch, log_time=int(log_time_ns), data=bytes(payload),
                            publish_time=int(publish_time_ns), sequence=int(sequence) & 0xFFFFFFFF)
        self.count[key] += 1
        if new and self._flush_new_channels:
            # A channel's first chunk carries its schema and channel records: put it on disk at once,
            # so that a file cut short by a crash still declares every channel it holds messages of.
            self.flush()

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
