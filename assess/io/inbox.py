"""The bounded queue between Zenoh's callbacks and a process's one worker thread.

Zenoh runs subscriber callbacks on its own threads; the node and the recorder only put each
message on an :class:`Inbox` there and do the work on one worker thread. The inbox is bounded
(memory stays flat however far the worker falls behind) and, when full, holds the callback for
up to ``block_s``: with the publishers on ``CongestionControl.BLOCK`` that wait travels back
over the link and slows the publisher down, so a worker that is only briefly slower loses
nothing. Only a worker stuck for longer than ``block_s`` makes the inbox drop a message, and
every drop is counted per stream and published in the process's status (``queue_dropped``).

Zenoh closes a link whose BLOCK publisher has waited more than
``transport/link/tx/queue/congestion_control/block/wait_before_close`` (5 s by default), so
``block_s`` must stay well below that.
"""

from __future__ import annotations

import queue
from collections import Counter

from assess.errors import ConfigError

__all__ = ["Inbox"]


class Inbox:
    """A bounded FIFO of messages with drop counters (module docstring).

    Parameters
    ----------
    maxsize : int
        Messages held at most.
    block_s : float
        How long a full inbox holds the producer (Zenoh's callback) before dropping, s.
    """

    def __init__(self, maxsize: int = 4096, block_s: float = 1.0):
        if not (isinstance(maxsize, int) and maxsize >= 1):
            raise ConfigError(f"queue size = {maxsize!r} messages: must be an integer >= 1")
        if not 0.0 <= block_s <= 4.0:
            raise ConfigError(f"queue block = {block_s!r} s: allowed 0..4 s (Zenoh closes a "
                              "link blocked for 5 s)")
        self.maxsize, self.block_s = maxsize, float(block_s)
        self._q: queue.Queue = queue.Queue(maxsize)
        self.dropped: Counter = Counter()
        self.high_water = 0  # the most messages held at once since the last status

    def put(self, stream: str, item) -> bool:
        """Queue ``item`` (of ``stream``); False, and counted, if it had to be dropped."""
        try:
            if self.block_s > 0:
                self._q.put(item, timeout=self.block_s)
            else:
                self._q.put_nowait(item)
        except queue.Full:
            self.dropped[stream] += 1
            return False
        n = self._q.qsize()
        if n > self.high_water:
            self.high_water = n
        return True

    def get(self, timeout: float | None = None):
        """The next item; raises :class:`queue.Empty` after ``timeout`` s."""
        return self._q.get(timeout=timeout)

    def get_nowait(self):
        return self._q.get_nowait()

    def qsize(self) -> int:
        return self._q.qsize()

    def empty(self) -> bool:
        return self._q.empty()

    def status(self) -> dict[str, int]:
        """The counters for a Status message (the high-water mark restarts after each)."""
        c = {"queue": self.qsize(), "queue_high": self.high_water,
             "queue_capacity": self.maxsize, "queue_dropped": sum(self.dropped.values()),
             **{f"queue_dropped_{k}": v for k, v in sorted(self.dropped.items())}}
        self.high_water = self.qsize()
        return c
