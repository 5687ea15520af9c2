"""A recording back onto Zenoh, as if its bridge were live; and a standalone recorder.

:func:`play` publishes a :class:`~replay.readers.Recording` with its original timing scaled
by ``speed`` (or as fast as possible), through the same publisher the simulated bridge uses
(:func:`sensors.service.publish`: BLOCK congestion control, the meta queryable, a liveliness
token and a status stream), so a node cannot tell it from the live bridge.

:func:`record_bridge` subscribes to every stream of a bridge and writes an MCAP file, chunks
closed at least every second (a killed recorder loses under a second; ``spanwise replay
recover`` makes the rest an indexed file). Zenoh's callbacks only put each message on a
bounded inbox (:mod:`assess.io.inbox`); one writer thread drains it.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterator

from assess.errors import ConfigError
from replay.readers import Recording

__all__ = ["play", "record_bridge", "stream_items"]

_MESSAGE = {"strain": "StrainFrame", "axles": "AxleEvent", "truth": "Truth"}


def stream_items(rec: Recording, t_from: float | None = None, t_to: float | None = None,
                 loops: int = 1) -> Iterator:
    """The recording's strain, axle and truth messages as publisher items in the order and
    timing of the data's own clock, relative to the first message (s ``t_from``..``t_to``
    of it), repeated ``loops`` times."""
    from sensors.service import StreamItem

    items = sorted(((st, d, t) for (st, d, _), t in zip(rec.items, rec.data_times(),
                                                          strict=True) if st in _MESSAGE),
                   key=lambda it: it[2])
    if not items:
        raise ConfigError(f"recording {rec.source}: no strain, axle or truth messages")
    t0 = items[0][2]
    lo = -float("inf") if t_from is None else t_from * 1e9
    hi = float("inf") if t_to is None else t_to * 1e9
    sel = [(st, d, t - t0) for st, d, t in items if lo <= t - t0 <= hi]
    if not sel:
        raise ConfigError(f"--from {t_from} --to {t_to}: no message in that stretch (the "
                          f"recording lasts {(items[-1][2] - t0) / 1e9:.1f} s)")
    base = sel[0][2]
    length = sel[-1][2] - base + 1
    k = 0
    for n in range(loops):
        for st, d, t in sel:
            k += 1
            yield StreamItem(int(t - base + n * length), k, st, _MESSAGE[st], d)


def play(rec: Recording, cfg, speed: float | None, t_from=None, t_to=None, loops: int = 1,
         wait_subscriber_s: float = 10.0) -> dict:
    """Publish the recording; ``speed`` None = as fast as possible. Returns the counters."""
    from sensors.service import publish

    if speed is not None and not speed > 0:
        raise ConfigError(f"speed = {speed!r}: must be > 0 (times real time)")
    if loops < 1:
        raise ConfigError(f"loops = {loops}: must be >= 1")
    meta = rec.meta
    if meta is None:
        raise ConfigError(f"recording {rec.source}: no bridge metadata to serve")
    return publish(stream_items(rec, t_from, t_to, loops), rec.bridge, meta, cfg, speed,
                   wait_subscriber_s)


def record_bridge(cfg, bridge: str, out, seconds: float | None = None,
                  stop: threading.Event | None = None, ready: threading.Event | None = None,
                  flush_s: float = 1.0, queue_size: int = 8192, queue_block_s: float = 1.0,
                  status_every_s: float = 1.0, rotate_s: float | None = None) -> dict:
    """Record every stream of ``bridge`` (spanwise/<bridge>/**; "*" for every bridge,
    spanwise/**) until ``seconds`` pass or ``stop`` is set; returns message counts per
    stream (and ``queue_dropped``, the messages the full inbox had to drop).

    The recorder publishes its own Status (process "record": messages written, inbox depth
    and drops) every ``status_every_s`` on spanwise/<bridge>/status/record, or on
    spanwise/recorder/status/record when recording every bridge; it is recorded too. With
    ``rotate_s`` a new file starts every ``rotate_s`` s (out, out.1, out.2, ...)."""
    import zenoh

    from assess.io.inbox import Inbox
    from assess.io.recording import Recorder
    from assess.io.zenoh_session import key, open_session
    from assess.wire import WireError, decode, encode

    names = {"strain": "StrainFrame", "axles": "AxleEvent", "truth": "Truth",
             "status": "Status", "assessment": "Assessment", "meta": "BridgeMeta"}
    every = bridge == "*"
    expr = "spanwise/**" if every else key(bridge, "**")
    status_key = key("recorder" if every else bridge, "status/record")
    inbox = Inbox(queue_size, queue_block_s)
    stop = stop or threading.Event()
    counts: dict[str, int] = {}
    t_end = time.monotonic() + seconds if seconds else float("inf")

    def write(rec, topic, data, t_ns):
        stream = topic.split("/", 2)[-1]
        name = names.get(stream.split("/")[0] if stream.startswith("status/") else stream)
        ok = name is not None
        if ok:
            try:
                decode(name, data)
            except WireError:
                ok = False
        if ok:
            rec.write(topic, name, data, t_ns)
        else:  # kept as it came, on a channel of its own
            rec.write_raw(topic + ("/rejected" if name else ""), data, t_ns)
        counts[stream] = counts.get(stream, 0) + 1
        return stream

    with Recorder(out, flush_s=flush_s, metadata={"bridge": bridge, "process": "record"},
                  rotate_s=rotate_s) as rec, open_session(cfg) as s:
        sub = s.declare_subscriber(expr, lambda smp: inbox.put(
            "any", (str(smp.key_expr), smp.payload.to_bytes(), time.time_ns())))
        pub = s.declare_publisher(status_key, encoding=zenoh.Encoding.APPLICATION_PROTOBUF)
        have_meta, next_ask = False, 0.0

        def ask_meta():
            for r in s.get(key(bridge, "meta"), timeout=0.5):
                if r.ok:
                    inbox.put("meta", (key(bridge, "meta"), r.ok.payload.to_bytes(),
                                       time.time_ns()))
                    return True
            return False

        def status(state):  # heard back through the subscription, so recorded too
            c = {"messages": rec.messages, **inbox.status()}
            data = encode("Status", bridge="*" if every else bridge, t_ns=time.time_ns(),
                          process="record", state=state, counter_names=list(c),
                          counter_values=list(c.values()))
            pub.put(data)
            return data

        if ready is not None:
            ready.set()
        last_status = time.monotonic()
        try:
            while not stop.is_set() and time.monotonic() < t_end:
                now = time.monotonic()
                if now - last_status >= status_every_s:
                    status("running")
                    last_status = now
                if not have_meta and not every and now >= next_ask:  # until answered
                    have_meta = ask_meta()
                    next_ask = time.monotonic() + 1.0
                try:
                    topic, data, t_ns = inbox.get(timeout=0.2)
                except queue.Empty:
                    rec.flush_if_due()
                    continue
                stream = write(rec, topic, data, t_ns)
                if stream == "meta":
                    have_meta = True
                elif not have_meta and not every:  # the sensors are up: ask
                    have_meta = ask_meta()
                    next_ask = time.monotonic() + 1.0
        finally:
            sub.undeclare()
            while True:  # what arrived before the subscriber went
                try:
                    topic, data, t_ns = inbox.get_nowait()
                except queue.Empty:
                    break
                write(rec, topic, data, t_ns)
            write(rec, status_key, status("finished"), time.time_ns())  # no longer heard
            pub.undeclare()
    counts["queue_dropped"] = sum(inbox.dropped.values())
    return counts
