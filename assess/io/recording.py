"""MCAP recordings: every stream of a run, self-describing (protobuf schemas in the file).

Channels are named by the Zenoh key of their stream (spanwise/<bridge>/strain, ...), so a
recording holds exactly what the wire carried. The writer compresses chunks with zstd and
closes a chunk at least every ``flush_s`` seconds of wall time, so a killed recorder loses at
most that much; :func:`read_messages` also reads a truncated file up to its last complete
chunk.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer

from assess.errors import ConfigError
from assess.wire.codec import PACKAGE, file_descriptor_set

__all__ = ["Recorder", "read_messages", "recording_is_complete", "recover"]

# what the mcap reader raises on a damaged or truncated file
_DAMAGED = (McapError, ValueError, EOFError, OSError, struct.error, KeyError, IndexError)


class Recorder:
    """Write messages to an MCAP file; a context manager."""

    def __init__(self, path: str | Path, flush_s: float = 1.0, metadata: dict | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._fh = self.path.open("wb")
        except OSError as exc:
            raise ConfigError(f"recording {self.path}: cannot write ({exc.strerror})") from None
        self._w = Writer(self._fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self._w.start(profile="", library="spanwise")
        if metadata:
            self._w.add_metadata("spanwise", {k: str(v) for k, v in metadata.items()})
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._fds = file_descriptor_set()
        self.flush_s = flush_s
        self._last_flush = time.monotonic()
        self.messages = 0

    def _channel(self, topic: str, message: str) -> int:
        if topic not in self._channels:
            if message not in self._schemas:
                self._schemas[message] = self._w.register_schema(
                    f"{PACKAGE}.{message}", "protobuf", self._fds)
            self._channels[topic] = self._w.register_channel(topic, "protobuf",
                                                             self._schemas[message])
            self._seq[topic] = 0
        return self._channels[topic]

    def write(self, topic: str, message: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        ch = self._channel(topic, message)
        self._seq[topic] += 1
        self._w.add_message(ch, log_time=int(log_time_ns),
                            publish_time=int(publish_time_ns if publish_time_ns is not None
                                             else log_time_ns),
                            data=data, sequence=self._seq[topic])
        self.messages += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_s:
            self.flush()

    def write_raw(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """A message kept as it came (no schema): what could not be decoded is still kept."""
        if topic not in self._channels:
            self._channels[topic] = self._w.register_channel(topic, "application/octet-stream",
                                                             0)
            self._seq[topic] = 0
        self._seq[topic] += 1
        self._w.add_message(self._channels[topic], log_time=int(log_time_ns),
                            publish_time=int(log_time_ns), data=data,
                            sequence=self._seq[topic])
        self.messages += 1

    def flush_if_due(self) -> None:
        """Close the chunk if ``flush_s`` has passed since the last one (call when idle)."""
        if time.monotonic() - self._last_flush >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        self._w.flush()  # ends the chunk: readable after a crash
        self._fh.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if self._fh.closed:
            return
        self._w.finish()
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_messages(path: str | Path) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, schema name, log time ns, payload) of every message, in file order.

    A complete file is read through its index; a truncated one (a killed writer) is read
    record by record up to the last complete chunk.
    """
    p = Path(path)
    with p.open("rb") as fh:
        try:
            reader = make_reader(fh)
            it = reader.iter_messages(log_time_order=False)
            items = [(ch.topic, sc.name if sc else "", m.log_time, m.data)
                     for sc, ch, m in it]
        except _DAMAGED:
            items = None
    if items is not None:
        yield from items
        return
    with p.open("rb") as fh:
        try:
            for sc, ch, m in NonSeekingReader(fh).iter_messages(log_time_order=False):
                yield ch.topic, sc.name if sc else "", m.log_time, m.data
        except _DAMAGED:
            return


def recording_is_complete(path: str | Path) -> bool:
    """Whether the file has its summary and footer (a writer that finished)."""
    with Path(path).open("rb") as fh:
        try:
            return make_reader(fh).get_summary() is not None
        except _DAMAGED:
            return False


def recover(path: str | Path, out: str | Path) -> int:
    """Copy every readable message of a (truncated) recording into a complete, indexed file;
    returns the number of messages kept."""
    src, dst = Path(path), Path(out)
    if src.resolve() == dst.resolve():
        raise ConfigError(f"recover: the output {dst} must differ from the input")
    n = 0
    with Recorder(dst, metadata={"recovered_from": src.name}) as rec:
        for topic, schema, t_ns, data in read_messages(src):
            if schema.startswith(PACKAGE + "."):
                rec.write(topic, schema[len(PACKAGE) + 1:], data, t_ns)
            else:
                rec.write_raw(topic, data, t_ns)
            n += 1
    return n
