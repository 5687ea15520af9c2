"""MCAP recordings: every stream of a run, self-describing (protobuf schemas in the file).

Channels are named by the Zenoh key of their stream (spanwise/<bridge>/strain, ...), so a
recording holds exactly what the wire carried. The writer compresses chunks with zstd and
closes a chunk at least every ``flush_s`` seconds of wall time, so a killed recorder loses at
most that much; :func:`read_messages` also reads a truncated file up to its last complete
chunk, and a damaged one: :func:`scan` checks every chunk's CRC and skips (and names, by
byte position) a damaged chunk, reading the rest.

A closed chunk is handed to the operating system, which survives a killed process but not a
power cut: the ``fsync`` policy says when the file is also forced onto the disk
(:func:`fsync_policy`): ``never`` (the kernel writes it back when it likes, typically within
30 s), ``chunk`` (the default: at every flush, when the chunk is closed on the clock, every
``flush_s``: a power cut loses at most the last ``flush_s`` and the sync under way), a number
of seconds N (at the first flush N s or more after the last sync: at most N + ``flush_s``
lost), or ``always`` (every message its own chunk, synced before the next is taken: nothing
written is lost, at a cost measured in docs/PERFORMANCE.md). Every policy but ``never`` also
syncs the file at its close and its folder when the file is created.
"""

from __future__ import annotations

import errno
import struct
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.writer import CompressionType, Writer
from zstandard import ZstdDecompressor, ZstdError

from assess.errors import ConfigError, RecordingError
from assess.wire.codec import PACKAGE, file_descriptor_set

__all__ = ["FSYNC_DEFAULT", "FSYNC_MAX_S", "FSYNC_POLICIES", "Recorder", "Scan", "free_name",
           "fsync_allowed", "fsync_policy", "read_messages", "recording_is_complete", "recover",
           "scan"]

# what a failed write means, in words
_CAUSES = {errno.ENOSPC: "disk full", errno.EDQUOT: "disk quota exceeded",
           errno.EFBIG: "file size limit reached", errno.EIO: "I/O error",
           errno.EROFS: "read-only disk"}


FSYNC_POLICIES = ("never", "chunk", "always")  # or a number of seconds between syncs
FSYNC_DEFAULT = "chunk"
FSYNC_MAX_S = 3600.0  # the longest interval between syncs, s


def fsync_allowed() -> str:
    """The fsync policies, in words (for error messages and --help)."""
    return (f"never, chunk, always, or seconds between syncs (a finite number > 0 and "
            f"<= {FSYNC_MAX_S:g} s)")


def fsync_policy(value) -> str | float:
    """A fsync policy checked: 'never', 'chunk', 'always' or a number of seconds
    (0 < N <= :data:`FSYNC_MAX_S`; '5', '5s' and 5.0 alike); a ConfigError naming the value
    and what is allowed otherwise."""
    import math

    if isinstance(value, str):
        v = value.strip().lower()
        if v in FSYNC_POLICIES:
            return v
        num = v[:-1].strip() if v.endswith("s") else v
    elif isinstance(value, bool):
        num = None
    else:
        num = value
    try:
        s = float(num)
    except (TypeError, ValueError, OverflowError):
        s = math.nan
    if not (math.isfinite(s) and 0 < s <= FSYNC_MAX_S):
        raise ConfigError(f"fsync = {value!r}: must be {fsync_allowed()}")
    return s


def _fsync_dir(path: Path) -> None:
    """Make a new file's name durable (its folder synced); where a folder cannot be opened
    or synced (some file systems), nothing."""
    import os

    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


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

    def sync(self) -> None:
        """Force what was written onto the disk (fsync)."""
        import os

        os.fsync(self._raw.fileno())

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
    syncs : int
        fsync calls made (the ``fsync`` policy: module docstring).
    siblings : tuple of str
        Suffixes of files that rotate with this one (the node's ``.rrd``): a rotation takes
        the first number free for the MCAP file and every sibling alike (node.1.mcap and
        node.1.rrd), so that no sibling of an earlier run is overwritten.
    on_rotate : callable or None
        Called with the new file's path and its siblings' (a list, in the order of
        ``siblings``) each time a rotation starts one (the node's view follows it).
    """

    def __init__(self, path: str | Path, flush_s: float = 1.0, metadata: dict | None = None,
                 rotate_s: float | None = None, fsync: str | float = FSYNC_DEFAULT,
                 siblings: tuple[str, ...] = (), on_rotate=None):
        if rotate_s is not None and not rotate_s > 0:
            raise ConfigError(f"rotate = {rotate_s!r} s: must be > 0")
        self.fsync = fsync_policy(fsync)
        self.syncs = 0
        self._last_sync = time.monotonic()
        self.siblings, self.on_rotate = tuple(siblings), on_rotate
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
        if self.fsync != "never":  # the file's name survives a power cut too
            _fsync_dir(self.path)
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
            first = self.paths[0]
            names = free_name(first, *(first.with_suffix(s) for s in self.siblings))
            self._start(names[0])
            if self.on_rotate is not None:
                self.on_rotate(names[0], names[1:])

    def _sync_if_due(self, closing: bool = False) -> None:
        """fsync after a chunk closed, as the policy says (raises OSError)."""
        if self.fsync == "never":
            return
        now = time.monotonic()
        if (closing or self.fsync in ("chunk", "always")
                or now - self._last_sync >= self.fsync):
            self._fh.sync()
            self.syncs += 1
            self._last_sync = now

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
        if self.fsync == "always" or time.monotonic() - self._last_flush >= self.flush_s:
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
            self._sync_if_due()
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
            self._sync_if_due(closing=True)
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
    """(topic, schema name, log time ns, payload) of every intact message, in file order.

    A complete file, a truncated one (a killed writer: read up to its last complete chunk)
    and a damaged one (every intact chunk is read) alike; :func:`scan` also says what is
    damaged.
    """
    yield from scan(path).messages


def recording_is_complete(path: str | Path) -> bool:
    """Whether the file has its summary and footer (a writer that finished), intact."""
    try:
        return scan(path).complete
    except OSError:
        return False


def recover(path: str | Path, out: str | Path, damage: list | None = None) -> int:
    """Copy every readable message of a truncated or damaged recording into a complete,
    indexed file; returns the number of messages kept (what is damaged is appended to
    ``damage``). Nothing recoverable: a ConfigError, and no file written."""
    src, dst = Path(path), Path(out)
    if src.resolve() == dst.resolve():
        raise ConfigError(f"recover: the output {dst} must differ from the input")
    try:
        s = scan(src)
    except OSError as exc:
        raise ConfigError(f"recording {src}: cannot read ({exc.strerror})") from None
    if damage is not None:
        damage.extend(s.damage)
    if not s.messages:
        why = (s.damage[0] if not s.is_mcap else
               "; ".join(s.damage[:2]) if s.damage else "it holds no messages")
        raise ConfigError(f"recover {src}: nothing to recover ({why}); no file written")
    n = 0
    with Recorder(dst, metadata={"recovered_from": src.name}) as rec:
        for topic, schema, t_ns, data in s.messages:
            if schema.startswith(PACKAGE + "."):
                rec.write(topic, schema[len(PACKAGE) + 1:], data, t_ns)
            else:
                rec.write_raw(topic, data, t_ns)
            n += 1
    return n


# -- reading, record by record, every CRC checked -----------------------------------------------
MAGIC = b"\x89MCAP0\r\n"
_KNOWN = set(range(0x01, 0x10))  # the MCAP format's record opcodes
_MAX_CHUNK = 1 << 30  # bytes uncompressed: the writer closes chunks at 1 MiB (one message
#                       may make one larger); a larger size is a damaged header


class _Bad(Exception):
    """A record that does not parse (the reason in words)."""


def _take(buf, pos: int, n: int, end: int) -> int:
    if n < 0 or pos + n > end:
        raise _Bad("a length runs past its record")
    return pos + n


def _str(buf, pos: int, end: int) -> tuple[str, int]:
    n = _take(buf, pos, 4, end)
    (k,) = struct.unpack_from("<I", buf, pos)
    e = _take(buf, n, k, end)
    try:
        return bytes(buf[n:e]).decode("utf-8"), e
    except UnicodeDecodeError:
        raise _Bad("a name is not UTF-8") from None


def _inner(buf, start: int, end: int, schemas: dict, channels: dict, out: list) -> None:
    """The records of a chunk (or of the data section outside chunks), ``out`` gets
    (channel id, log time, payload) of each message; schemas and channels are added."""
    pos = start
    while pos < end:
        if pos + 9 > end:
            raise _Bad("a record header is cut off")
        op, ln = buf[pos], struct.unpack_from("<Q", buf, pos + 1)[0]
        b = pos + 9
        e = _take(buf, b, ln, end)
        if op == 0x03:  # schema
            if ln < 2:
                raise _Bad("a schema record is too short")
            sid = struct.unpack_from("<H", buf, b)[0]
            name, q = _str(buf, b + 2, e)
            _enc, q = _str(buf, q, e)
            schemas[sid] = name
        elif op == 0x04:  # channel
            if ln < 4:
                raise _Bad("a channel record is too short")
            cid, sid = struct.unpack_from("<HH", buf, b)
            topic, q = _str(buf, b + 4, e)
            channels[cid] = (topic, sid)
        elif op == 0x05:  # message
            if ln < 22:
                raise _Bad("a message record is too short")
            cid, _seq, t = struct.unpack_from("<HIQ", buf, b)
            out.append((cid, t, bytes(buf[b + 22:e])))
        elif op not in _KNOWN:
            raise _Bad(f"unknown record opcode 0x{op:02x}")
        pos = e


def _chunk(buf, b: int, e: int, schemas: dict, channels: dict) -> tuple[list, int, int]:
    """A chunk record's body [b, e): its messages, CRC-checked; raises _Bad."""
    if e - b < 28:
        raise _Bad("chunk header cut off")
    t0, t1, usize, crc = struct.unpack_from("<QQQI", buf, b)
    comp, q = _str(buf, b + 28, e)
    n = _take(buf, q, 8, e)
    (k,) = struct.unpack_from("<Q", buf, q)
    if n + k != e:
        raise _Bad("its records' length does not match the chunk's")
    data = bytes(buf[n:e])
    if usize > _MAX_CHUNK:
        raise _Bad(f"its header says {usize} bytes uncompressed, more than any chunk holds")
    if comp == "zstd":
        try:
            data = ZstdDecompressor().decompress(data, max_output_size=usize)
        except (ZstdError, MemoryError):
            raise _Bad("its data does not decompress (zstd)") from None
    elif comp == "lz4":
        try:
            import lz4.frame
            data = lz4.frame.decompress(data)
        except Exception:  # noqa: BLE001 (lz4 raises RuntimeError and others)
            raise _Bad("its data does not decompress (lz4)") from None
    elif comp != "":
        raise _Bad(f"unknown compression {comp[:20]!r}")
    if len(data) != usize:
        raise _Bad(f"{len(data)} bytes uncompressed, its header says {usize}")
    if crc != 0 and zlib.crc32(data) != crc:
        raise _Bad("CRC mismatch")
    out: list = []
    _inner(data, 0, len(data), schemas, channels, out)
    return out, t0, t1


@dataclass
class Scan:
    """What :func:`scan` found in a file: the messages of every intact part, in file order,
    as (topic, schema name, log time ns, payload); each damaged part in words, with its byte
    position; whether the file has its summary and footer (a writer that finished)."""

    messages: list = field(default_factory=list)
    damage: list = field(default_factory=list)
    complete: bool = False
    truncated_at: int | None = None
    is_mcap: bool = True
    expected: int | None = None  # the messages the summary counts, if it is intact


def _inferred_end(buf, b: int, size: int) -> int | None:
    """Where a chunk whose body starts at ``b`` ends by its own contents (its compression's
    name and its records' length), if that chunk is intact; else None."""
    try:
        if b + 32 > size:
            return None
        (k,) = struct.unpack_from("<I", buf, b + 28)
        q = b + 32 + k
        if q + 8 > size:
            return None
        e = q + 8 + struct.unpack_from("<Q", buf, q)[0]
        if e > size:
            return None
        _chunk(buf, b, e, {}, {})
        return e
    except _Bad:
        return None


def _next_chunk(buf, pos: int, size: int) -> int | None:
    """The next position from ``pos`` where a chunk record with an intact CRC starts."""
    while True:
        pos = buf.find(b"\x06", pos, size)
        if pos < 0 or pos + 9 > size:
            return None
        ln = struct.unpack_from("<Q", buf, pos + 1)[0]
        if pos + 9 + ln <= size:
            try:
                _chunk(buf, pos + 9, pos + 9 + ln, {}, {})
                return pos
            except _Bad:
                pass
        pos += 1


def scan(path: str | Path) -> Scan:
    """Read an MCAP file record by record, checking what can be checked: the magic, every
    chunk's CRC (of its uncompressed data), its length and structure, the data section's CRC
    and the summary's when the writer wrote them. A damaged chunk is skipped (its messages
    are not read: which of them are intact cannot be known) and named by its byte position;
    reading goes on at the next intact chunk. Raises OSError if the file cannot be read."""
    p = Path(path)
    with p.open("rb") as fh:
        buf = fh.read()
    size, s = len(buf), Scan()
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}
    raw: list[tuple[int, int, bytes]] = []
    if buf[:8] != MAGIC:
        if size < 8 or sum(a != b for a, b in zip(buf[:8], MAGIC, strict=True)) > 2:
            s.is_mcap = False  # (a bit or two flipped in it is damage; more: another kind)
            what = ("empty (0 bytes)" if size == 0 else
                    f"every one of its {size} bytes is zero" if not any(buf) else
                    f"it does not start with the MCAP magic (it starts {bytes(buf[:12])!r})")
            s.damage.append(f"not an MCAP file (or damaged from byte 0): {what}")
            if _next_chunk(buf, 0, size) is None:
                return s
        else:
            s.damage.append("damaged: the magic at byte 0")
    pos, data_end, visited = 8, None, set()
    while pos < size:
        if pos + 9 > size:
            s.truncated_at = pos
            break
        op, ln = buf[pos], struct.unpack_from("<Q", buf, pos + 1)[0]
        b, e = pos + 9, pos + 9 + ln
        if op not in _KNOWN or e > size:
            if op == 0x06:
                visited.add(pos)
                e2 = _inferred_end(buf, b, size)
                if e2 is not None:  # its contents say where it ends: read them
                    msgs, _, _ = _chunk(buf, b, e2, schemas, channels)
                    s.damage.append(f"damaged: the length of the chunk record at byte {pos} "
                                    f"(its contents, CRC-checked, are read)")
                    raw.extend(msgs)
                    pos = e2
                    continue
            nxt = _next_chunk(buf, pos + 1, size)
            # a file that ends as a finished one does (a footer, the magic) is not truncated
            ends = size >= pos + 37 + 8 and buf[size - 8:] == MAGIC and buf[size - 37] == 0x02
            if op in _KNOWN and nxt is None and op != 0x02 and not ends:
                s.truncated_at = pos  # the last record is cut off: a killed writer
                break
            s.damage.append(f"damaged: record at byte {pos} (opcode 0x{op:02x}, length {ln}: "
                            + ("unknown kind" if op not in _KNOWN else "runs past the end")
                            + ("); reading went on through the summary's index" if
                               nxt is None and ends else
                               "); the rest of the file is not readable" if nxt is None
                               else f"); reading went on at the chunk at byte {nxt}"))
            if nxt is None:
                data_end = pos if ends else None  # the summary's index reads what follows
                break
            pos = nxt
            continue
        if op == 0x06:
            visited.add(pos)
            try:
                msgs, t0, t1 = _chunk(buf, b, e, schemas, channels)
            except _Bad as exc:
                s.damage.append(f"damaged: chunk at byte {pos} ({exc}); its messages are not "
                                f"read")
            else:
                if msgs and (min(m[1] for m in msgs) != t0 or max(m[1] for m in msgs) != t1):
                    s.damage.append(f"damaged: chunk header at byte {pos} (its times disagree "
                                    f"with its messages'; the messages, CRC-checked, are read)")
                raw.extend(msgs)
        elif op in (0x03, 0x04, 0x05):
            try:
                _inner(buf, pos, e, schemas, channels, raw)
            except _Bad as exc:
                s.damage.append(f"damaged: record at byte {pos} ({exc})")
        elif op == 0x0F:  # data end: the data section's CRC, if written
            data_end = pos
            crc = struct.unpack_from("<I", buf, b)[0] if ln >= 4 else 0
            if crc and zlib.crc32(buf[:pos]) != crc:
                s.damage.append(f"damaged: the data section (its CRC in the data end record "
                                f"at byte {pos} does not match)")
            pos = e
            break
        elif op == 0x02:
            break
        pos = e
    if data_end is not None:
        for off, length in _summary(buf, pos, size, s, schemas, channels):
            if off in visited or not 8 <= off < size - 9 or buf[off] != 0x06:
                continue
            try:
                if not 9 <= length <= size - off:
                    raise _Bad("its length in the index runs past the end")
                msgs, _, _ = _chunk(buf, off + 9, off + length, schemas, channels)
            except _Bad as exc:
                s.damage.append(f"damaged: chunk at byte {off} ({exc}); its messages are not "
                                f"read")
                continue
            s.damage.append(f"damaged: the records before the chunk at byte {off} (reading "
                            f"record by record passed it by); the chunk, found through the "
                            f"index and CRC-checked, is read")
            raw.extend(msgs)
    if s.expected is not None and s.expected != len(raw):
        s.damage.append(f"damaged: {len(raw)} of the {s.expected} messages its summary counts "
                        f"are readable")
    for cid, t, d in raw:
        ch = channels.get(cid)
        if ch is None:
            s.damage.append(f"damaged: a message on channel {cid}, whose definition is in a "
                            f"damaged part; not read")
            continue
        s.messages.append((ch[0], schemas.get(ch[1], ""), t, d))
    return s


def _summary(buf, pos: int, size: int, s: Scan, schemas: dict,
             channels: dict) -> list[tuple[int, int]]:
    """The summary and footer after the data end record at ``pos``: checked, and the
    channels it repeats used for messages whose chunk of definition was damaged; returns
    the chunk records' byte positions and lengths its index lists (none if it is
    damaged)."""
    f = size - 8 - 29  # the footer record: opcode, length, two offsets, a CRC
    if f < pos or buf[f] != 0x02 or buf[size - 8:] != MAGIC:
        s.damage.append(f"damaged: the summary or footer (after byte {pos}): the footer or "
                        f"the closing magic is not where it belongs")
        return []
    start, _off, crc = struct.unpack_from("<QQI", buf, f + 9)
    lo = start if start else f
    if crc and (not pos <= lo <= f or zlib.crc32(buf[lo:f + 25]) != crc):
        s.damage.append(f"damaged: the summary or footer (bytes {lo}-{size}): CRC mismatch")
        return []
    s.complete = True
    sch: dict = {}
    chs: dict = {}
    offsets: list[tuple[int, int]] = []
    q = lo
    try:
        _inner(buf, lo, f, sch, chs, [])
        while q < f:  # the chunk index records (opcode 0x08): where every chunk starts
            op, ln = buf[q], struct.unpack_from("<Q", buf, q + 1)[0]
            if op == 0x08 and ln >= 32:  # (start and length of the chunk record)
                offsets.append(struct.unpack_from("<QQ", buf, q + 9 + 16))
            elif op == 0x0B and ln >= 8:  # statistics: how many messages the file holds
                s.expected = struct.unpack_from("<Q", buf, q + 9)[0]
            q += 9 + ln
    except (_Bad, struct.error):
        pass
    for k, v in sch.items():
        schemas.setdefault(k, v)
    for k, v in chs.items():
        channels.setdefault(k, v)
    return offsets
