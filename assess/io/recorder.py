"""The live recorder: every stream of a bridge (or of every bridge) into an MCAP file.

:func:`record_bridge` subscribes to spanwise/<bridge>/** and writes each message on the
channel of its key (:class:`~assess.io.recording.Recorder`: chunks closed at least every
second, so a killed recorder loses under a second; ``spanwise replay recover`` makes the
rest an indexed file). The assessments come through Zenoh's advanced subscriber, which
recovers from the node's cache what a lost link took (and, at the start, what the node
published before: a restarted recorder records again the assessments the node still keeps,
each with its crossing number). A message that does not decode as its stream's schema is
kept as it came on ``<key>/rejected``. Zenoh's callbacks only put each message on a bounded inbox
(:mod:`assess.io.inbox`); one writer thread drains it.
"""

from __future__ import annotations

import queue
import threading
import time

from assess.wire import WireError, decode, encode
from assess.wire.streams import (
    ALIVE_RECORD,
    ASSESSMENT,
    EVERY,
    META,
    RECORDER,
    REJECTED,
    SCHEMAS,
    STATUS,
    STATUS_RECORD,
    all_bridges,
    key,
    parse_key,
)

__all__ = ["record_bridge"]


def record_bridge(cfg, bridge: str, out, seconds: float | None = None,
                  stop: threading.Event | None = None, ready: threading.Event | None = None,
                  flush_s: float = 1.0, queue_size: int = 8192, queue_block_s: float = 1.0,
                  status_every_s: float = 1.0, rotate_s: float | None = None,
                  fsync: str | float = "chunk") -> dict:
    """Record every stream of ``bridge`` until ``seconds`` pass or ``stop`` is set.

    The recorder declares the liveliness token spanwise/<bridge>/alive/record (of
    spanwise/recorder/ when recording every bridge) and publishes its own Status (process
    "record": messages written, inbox depth and drops) every ``status_every_s`` on
    spanwise/<bridge>/status/record, or on spanwise/recorder/status/record when recording
    every bridge; it is recorded too. With ``rotate_s`` a new file starts every ``rotate_s``
    s (out, out.1, out.2, ...).

    Parameters
    ----------
    cfg : zenoh.Config
    bridge : str
        The bridge (spanwise/<bridge>/**), or "*" for every bridge (spanwise/**).
    out : path
    seconds : float or None
    stop, ready : threading.Event or None
        Set ``stop`` to end the recording; ``ready`` is set once subscribed.
    flush_s, rotate_s : float
        Chunks closed at least every ``flush_s`` s; a new file every ``rotate_s`` s.
    fsync : str or float
        When the file is forced onto the disk (:func:`assess.io.recording.fsync_policy`).
    queue_size, queue_block_s : int, float
        The inbox (:mod:`assess.io.inbox`).
    status_every_s : float

    Returns
    -------
    dict
        Message counts per stream, and ``queue_dropped`` (the messages the full inbox had
        to drop).
    """
    import zenoh

    from assess.io.inbox import Inbox
    from assess.io.meta import ask_meta
    from assess.io.recording import Recorder
    from assess.io.zenoh_session import declare_reliable_subscriber, open_session

    every = bridge == "*"
    expr = all_bridges() if every else key(bridge, EVERY)
    status_key = key(RECORDER if every else bridge, STATUS_RECORD)
    inbox = Inbox(queue_size, queue_block_s)
    stop = stop or threading.Event()
    counts: dict[str, int] = {}
    t_end = time.monotonic() + seconds if seconds else float("inf")

    def write(rec, topic, data, t_ns):
        k = parse_key(topic)
        stream = k.path if k is not None else topic
        name = None if k is None or k.rejected else k.schema
        ok = name is not None
        if ok:
            try:
                decode(name, data)
            except WireError:
                ok = False
        if ok:
            rec.write(topic, name, data, t_ns)
        else:  # kept as it came, on a channel of its own
            rec.write_raw(topic + (f"/{REJECTED}" if name else ""), data, t_ns)
        counts[stream] = counts.get(stream, 0) + 1
        return stream

    with Recorder(out, flush_s=flush_s, metadata={"bridge": bridge, "process": "record"},
                  rotate_s=rotate_s, fsync=fsync) as rec, open_session(cfg) as s:
        def put(smp):
            inbox.put("any", (str(smp.key_expr), smp.payload.to_bytes(), time.time_ns()))

        def put_plain(smp):  # the assessments come through their own subscriber
            k = parse_key(str(smp.key_expr))
            if k is None or k.stream != ASSESSMENT:
                put(smp)

        sub = s.declare_subscriber(expr, put_plain)
        # the assessments through Zenoh's advanced subscriber: what a lost link took is
        # recovered from the node's cache once it is back (assess.io.zenoh_session)
        sub_a = declare_reliable_subscriber(
            s, all_bridges(ASSESSMENT) if every else key(bridge, ASSESSMENT), put)
        pub = s.declare_publisher(status_key, encoding=zenoh.Encoding.APPLICATION_PROTOBUF)
        # what `replay play --wait-for record` waits for
        token = s.liveliness().declare_token(key(RECORDER if every else bridge, ALIVE_RECORD))
        have_meta, next_ask = False, 0.0

        def ask():
            data = ask_meta(s, bridge, 0.5)
            if data is not None:
                inbox.put(META, (key(bridge, META), data, time.time_ns()))
            return data is not None

        def status(state):  # heard back through the subscription, so recorded too
            c = {"messages": rec.messages, **inbox.status()}
            data = encode(SCHEMAS[STATUS], bridge="*" if every else bridge,
                          t_ns=time.time_ns(), process="record", state=state,
                          counter_names=list(c), counter_values=list(c.values()))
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
                    have_meta = ask()
                    next_ask = time.monotonic() + 1.0
                try:
                    topic, data, t_ns = inbox.get(timeout=0.2)
                except queue.Empty:
                    rec.flush_if_due()
                    continue
                stream = write(rec, topic, data, t_ns)
                if stream == META:
                    have_meta = True
                elif not have_meta and not every:  # the sensors are up: ask
                    have_meta = ask()
                    next_ask = time.monotonic() + 1.0
        finally:
            sub.undeclare()
            sub_a.undeclare()
            while True:  # what arrived before the subscriber went
                try:
                    topic, data, t_ns = inbox.get_nowait()
                except queue.Empty:
                    break
                write(rec, topic, data, t_ns)
            write(rec, status_key, status("finished"), time.time_ns())  # no longer heard
            pub.undeclare()
            token.undeclare()
    counts["queue_dropped"] = sum(inbox.dropped.values())
    return counts
