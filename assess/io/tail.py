"""Every stream of a bridge as it arrives, one summary each (``spanwise sensors tail``).

:func:`watch` subscribes to ``spanwise/<bridge>/**`` and to the bridge's liveliness tokens,
asks the sensors' meta as it starts and again whenever the sensors come up (a run that began
before this link came up is still described once), and yields one summary per message
(:mod:`assess.wire.summary`); a message that does not decode is counted and yields a
``rejected`` summary. The assessments come through Zenoh's advanced subscriber: those a
lost link took are shown once it is back, and, at the start, those the node still keeps.
"""

from __future__ import annotations

import queue
import time
from collections.abc import Iterator

from assess.io.zenoh_session import declare_reliable_subscriber, open_session
from assess.wire import FrameCounters, WireError
from assess.wire.streams import ALIVE_ANY, ASSESSMENT, EVERY, META, key, parse_key
from assess.wire.summary import meta_summary, summarize

__all__ = ["watch"]


def watch(zenoh_config, bridge: str, seconds: float = 0.0, count: int = 0,
          counters: FrameCounters | None = None) -> Iterator[dict]:
    """Summaries of a bridge's messages until ``seconds`` pass or ``count`` messages came
    (0: no limit).

    Parameters
    ----------
    zenoh_config : zenoh.Config
    bridge : str
    seconds, count : float, int
    counters : FrameCounters or None
        Counts the messages shown (``ok``) and those that did not decode.

    Yields
    ------
    dict
    """
    from zenoh import SampleKind

    counters = FrameCounters() if counters is None else counters
    q: queue.Queue = queue.Queue(maxsize=10000)
    with open_session(zenoh_config) as s:
        def put(smp):
            q.put((str(smp.key_expr), smp.payload.to_bytes()))

        def put_plain(smp):  # the assessments come through their own subscriber
            if str(smp.key_expr) != key(bridge, ASSESSMENT):
                put(smp)

        sub = s.declare_subscriber(key(bridge, EVERY), put_plain)
        # the assessments through Zenoh's advanced subscriber: none lost with a link
        sub_a = declare_reliable_subscriber(s, key(bridge, ASSESSMENT), put)
        alive = s.liveliness().declare_subscriber(key(bridge, ALIVE_ANY), lambda smp: q.put(
            ("liveliness", (str(smp.key_expr), smp.kind == SampleKind.PUT))), history=True)
        meta_shown = False  # since the sensors last came up: shown once per run

        def asked_meta():
            for r in s.get(key(bridge, META), timeout=2.0):  # (if the sensors are up)
                if r.ok:
                    return meta_summary(r.ok.payload.to_bytes())
            return None

        try:
            if (m := asked_meta()) is not None:
                meta_shown = True
                yield m
            t_end = time.monotonic() + seconds if seconds else float("inf")
            n = 0
            while time.monotonic() < t_end and (not count or n < count):
                try:
                    k, data = q.get(timeout=0.2)
                except queue.Empty:
                    continue
                if k == "liveliness":
                    topic, up = data
                    process = topic.rsplit("/", 1)[-1]
                    yield {"stream": "liveliness", "process": process,
                           "state": "up" if up else "gone", "key": topic}
                    if process == "sensors":
                        meta_shown = meta_shown and up
                        if up and not meta_shown and (m := asked_meta()) is not None:
                            meta_shown = True
                            yield m
                    continue
                sk = parse_key(k)
                if sk is None or sk.rejected or (sk.stream == META and meta_shown):
                    continue
                try:
                    d = summarize(sk.stream, sk.kind, data)
                except WireError as exc:
                    counters.reject(exc)
                    d = {"stream": sk.stream, "rejected": exc.kind, "reason": str(exc)}
                else:
                    if d is None:
                        continue
                    counters["ok"] += 1
                    meta_shown = meta_shown or sk.stream == META
                yield d
                n += 1
        finally:
            sub.undeclare()
            sub_a.undeclare()
            alive.undeclare()
