"""MCAP recordings: every stream of a run, self-describing (protobuf schemas in the file).

Channels are named by the Zenoh key of their stream (spanwise/<bridge>/strain, ...), so a
recording holds exactly what the wire carried. The writer compresses chunks with zstd and
closes a chunk at least every ``flush_s`` seconds of wall time, so a killed recorder loses at
most that much; :func:`read_messages` also reads a truncated file up to its last complete
chunk.
"""

from __future__ import annotations

import errno
import struct
import time
from collections.abc import Iterator
from pathlib import Path

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer
from zstandard import ZstdError

from assess.errors import ConfigError, RecordingError
from assess.wire.codec import PACKAGE, file_descriptor_set

__all__ = ["Recorder", "free_name", "read_messages", "recording_is_complete", "recover"]

# what the mcap reader raises on a damaged or truncated file (also: a zstd or lz4 chunk that
# does not decompress; a damaged record length, which it tries to allocate or cannot index)
_DAMAGED = (McapError, ValueError, EOFError, OSError, struct.error, KeyError, IndexError,
            ZstdError, RuntimeError, MemoryError, OverflowError)

# what a failed write means, in words
_CAUSES = {errno.ENOSPC: "disk full", errno.EDQUOT: "disk quota exceeded",
           errno.EFBIG: "file size limit reached", errno.EIO: "I/O error",
           errno.EROFS: "read-only disk"}


def free_name(*paths: str | Path) -> list[Path]:
    """The paths if none exists yet, else the same names with the first free number added
    to all of them alike (node.mcap, node.rrd -> node.1.mcap, node.1.rrd): a restarted
    process never overwrites what an earlier run recorded."""
    ps = [Path(p) for p in paths]
    k = 0
    while True:
        cand = ps if k == 0 else [p.with_name(f"{p.stem}.{k}{p.suffix}") for p in ps]
        if not any(c.is_file() for c in cand):  # (a device such as /dev/null is used as is)
            return cand
        k += 1


class _File:
    """The file under the MCAP writer, unbuffered: each record reaches the OS whole or the
    write raises, and nothing is left in a buffer to be written again when it is closed (a
    failed write leaves at most a partial last record, which the readers skip)."""

    def __init__(self, path: Path):
        self._raw = path.open("wb", buffering=0)
        self.pos = 0  # bytes handed to the OS
        self.chunks = 0  # chunk records written whole (the writer writes each on its own)

    def write(self, data) -> int:
        view = memoryview(data)
        if not len(view):
            return 0
        chunk = view[0] == Opcode.CHUNK
        while len(view):
            n = self._raw.write(view)  # short near the limit; the next write raises
            self.pos += n
            view = view[n:]
        self.chunks += chunk
        return len(data)

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:  # nothing buffered
        pass

    @property
    def closed(self) -> bool:
        return self._raw.closed

    def close(self) -> None:
        self._raw.close()

    def close_quietly(self) -> None:
        try:
            self._raw.close()
        except OSError:
            pass


class Recorder:
    """Write messages to an MCAP file; a context manager.

    A write, flush or close that fails (disk full, file too large, I/O error) raises one
    :class:`~assess.errors.RecordingError` naming the file, the cause and how many messages
    are on disk; the recorder then writes nothing more, and :meth:`close` (the end of a
    ``with`` block) does not raise again. What is on disk stays readable by
    :func:`read_messages` and can be copied to another disk by :func:`recover`.

    Attributes
    ----------
    messages : int
        Messages given to :meth:`write` and :meth:`write_raw`.
    messages_on_disk : int
        Of those, the ones in complete chunks handed to the OS (the first ones, in order):
        readable after a crash or a failed write.
    error : RecordingError or None
        The failure, once one happened.
    path, paths : Path, list of Path
        The file being written; every file written (with ``rotate_s``, a new one starts at
        the first flush after each ``rotate_s`` s: name, name.1, name.2, ...).
    """

    def __init__(self, path: str | Path, flush_s: float = 1.0, metadata: dict | None = None,
                 rotate_s: float | None = None):
        if rotate_s is not None and not rotate_s > 0:
            raise ConfigError(f"rotate = {rotate_s!r} s: must be > 0")
        self.flush_s, self.rotate_s = flush_s, rotate_s
        self._metadata = metadata
        self._fds = file_descriptor_set()
        self._seq: dict[str, int] = {}  # per topic, continued across rotated files
        self.messages = 0
        self.messages_on_disk = 0
        self.error: RecordingError | None = None
        self.paths: list[Path] = []  # every file written, in order
        self._start(Path(path))

    def _start(self, path: Path) -> None:
        """Open ``path`` and write the file's header (and its metadata)."""
        self.path = path
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._fh = _File(self.path)
        except OSError as exc:
            raise ConfigError(f"recording {self.path}: cannot write ({exc.strerror})") from None
        self.paths.append(self.path)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._last_flush = self._started = time.monotonic()
        try:
            self._w = Writer(self._fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
            self._w.start(profile="", library="spanwise")
            if self._metadata:
                self._w.add_metadata("spanwise", {k: str(v)
                                                  for k, v in self._metadata.items()})
        except OSError as exc:
            self._fail(exc)

    def _rotate_if_due(self) -> None:
        """Finish this file and go on in the next (node.mcap, node.1.mcap, ...) once it has
        been written for ``rotate_s``: files of bounded size, each complete."""
        if self.rotate_s is not None and time.monotonic() - self._started >= self.rotate_s:
            self.close()
            self._start(free_name(self.paths[0])[0])

    # -- failure ---------------------------------------------------------------------------
    def _fail(self, exc: OSError):
        """Record the first failure, close the file without writing more, raise."""
        if self.error is None:
            cause = _CAUSES.get(exc.errno, "write failed")
            why = exc.strerror or str(exc)
            n, k = self.messages, self.messages_on_disk
            if k == 0:
                kept = "nothing is on disk"
            elif k == n:
                kept = f"all {k} are on disk but the file is not finished"
            else:
                kept = f"the first {k} are on disk"
            err = RecordingError(f"recording {self.path}: {cause} ({why}) after {n} messages; "
                                 f"{kept}")
            err.path, err.errno, err.strerror = self.path, exc.errno, why
            err.messages, err.messages_on_disk = n, k
            self.error = err
            self._fh.close_quietly()
            raise err from exc
        self._refuse()

    def _refuse(self):
        """After a failure: raise it again (a fresh copy), write nothing."""
        again = RecordingError(str(self.error))
        again.__dict__.update(self.error.__dict__)
        raise again

    # -- writing ---------------------------------------------------------------------------
    def _channel(self, topic: str, message: str) -> int:
        if topic not in self._channels:
            if message not in self._schemas:
                self._schemas[message] = self._w.register_schema(
                    f"{PACKAGE}.{message}", "protobuf", self._fds)
            self._channels[topic] = self._w.register_channel(topic, "protobuf",
                                                             self._schemas[message])
            self._seq.setdefault(topic, 0)
        return self._channels[topic]

    def _chunked(self, chunks: int) -> int:
        """If a chunk record reached the file since ``chunks`` were counted, every message
        so far is in it (readable even if its index is not); the chunk count now."""
        if self._fh.chunks != chunks:
            self.messages_on_disk = self.messages
        return self._fh.chunks

    def _add(self, topic: str, message: str | None, data: bytes, log_time_ns: int,
             publish_time_ns: int) -> None:
        if self.error is not None:
            self._refuse()
        given, chunks = self.messages + 1, self._fh.chunks
        try:
            if message is None:  # kept as it came, no schema
                if topic not in self._channels:
                    self._channels[topic] = self._w.register_channel(
                        topic, "application/octet-stream", 0)
                    self._seq.setdefault(topic, 0)
                ch = self._channels[topic]
            else:
                ch = self._channel(topic, message)  # may end a chunk without this message
            chunks = self._chunked(chunks)
            self.messages = given
            self._seq[topic] += 1
            self._w.add_message(ch, log_time=int(log_time_ns), publish_time=int(publish_time_ns),
                                data=data, sequence=self._seq[topic])
        except OSError as exc:
            self._chunked(chunks)
            self.messages = given
            self._fail(exc)
        self._chunked(chunks)
        if time.monotonic() - self._last_flush >= self.flush_s:
            self.flush()

    def write(self, topic: str, message: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        self._add(topic, message, data, log_time_ns,
                  publish_time_ns if publish_time_ns is not None else log_time_ns)

    def write_raw(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """A message kept as it came (no schema): what could not be decoded is still kept."""
        self._add(topic, None, data, log_time_ns, log_time_ns)

    def flush_if_due(self) -> None:
        """Close the chunk if ``flush_s`` has passed since the last one (call when idle)."""
        if time.monotonic() - self._last_flush >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        """End the chunk: what was written so far is readable after a crash."""
        if self.error is not None:
            self._refuse()
        chunks = self._fh.chunks
        try:
            self._w.flush()
        except OSError as exc:
            self._chunked(chunks)
            self._fail(exc)
        self.messages_on_disk = self.messages
        self._last_flush = time.monotonic()
        self._rotate_if_due()

    def close(self) -> None:
        """Finish the file (its index and footer). After a failure: only release it."""
        if self._fh.closed:
            return
        chunks = self._fh.chunks
        try:
            self._w.flush()  # the last chunk, counted on disk before the index goes
            self.messages_on_disk = self.messages
            self._w.finish()
            self._fh.close()
        except OSError as exc:
            self._chunked(chunks)
            self._fail(exc)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None or not isinstance(exc, Exception):
            self.close()  # none, or Ctrl-C: a failed finish is the news
            return
        try:  # the block's own error stays the one raised
            self.close()
        except RecordingError as err:
            if err is not exc:
                exc.add_note(str(err))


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
