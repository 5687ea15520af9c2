"""The live assessment node: one bridge's gauge stream in, each crossing's assessment out.

This is the one place that joins the network (Zenoh), the estimation, the recording (MCAP)
and the view (Rerun). The node

- subscribes to spanwise/<bridge>/strain, /axles, /truth and /status (the sensors' status;
  truth and status are recorded, never read by the estimator);
- feeds every message to :func:`assess.estimation.ingest.ingest`, the pure per-message
  logic (decoding, sequencing, the :class:`~assess.estimation.online.OnlineAssessor`, which
  assesses each crossing as soon as its last axle has left the span);
- publishes each crossing's Assessment on spanwise/<bridge>/assessment and its own Status
  (frames in, frames rejected and lost, restarts, lag, filter health) every second on
  spanwise/<bridge>/status/node, with a liveliness token spanwise/<bridge>/alive/node;
- writes every input and output to an MCAP file, flushed at least every second;
- logs strains, the moment along the span, the COP, the axles and the factors to Rerun.

Zenoh's callbacks only put the payload on a bounded inbox (:mod:`assess.io.inbox`: a full
one holds the publisher back, then drops and counts); one worker thread (the caller of
:meth:`AssessmentNode.run`) passes each message through ``ingest`` and does what its outcome
says: records, publishes, logs. :meth:`AssessmentNode.run_offline` does the same over a
recording, so a replayed recording gives the same assessments. This module holds only the
node's lifecycle and its I/O; the sensors' meta is asked for by :mod:`assess.io.meta`.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from assess.estimation.ingest import (
    NodeCounters,
    assessment_message,
    exit_key,
    ingest,
    residual_health,
    to_ns,
)
from assess.estimation.online import CrossingResult, OnlineAssessor
from assess.wire import encode
from assess.wire.streams import (
    ALIVE,
    ALIVE_NODE,
    ALIVE_SENSORS,
    ASSESSMENT,
    AXLES,
    META,
    REJECTED,
    SCHEMAS,
    SENSOR_STREAMS,
    STATUS,
    STATUS_NODE,
    STRAIN,
    key,
)

__all__ = ["AssessmentNode"]

log = logging.getLogger(__name__)

# rejected messages are recorded up to this rate, the rest counted (rejected_not_recorded):
# a flood of garbage must not fill the disk. 16,000 bytes/s with a 64 kB burst keeps ten
# minutes of any flood under 10 MB on disk; 20 messages/s keep enough of each kind to see
# what came
REJECTED_BYTES_PER_S, REJECTED_BURST_BYTES = 16_000, 64_000
REJECTED_MSGS_PER_S, REJECTED_BURST_MSGS = 20, 100
REJECTED_SUMMARY_S = 1.0  # rejections are logged as one line per interval, not one each
EXIT_CLOCKS = 256  # exits kept for the latency clock (of earlier axles, or failed crossings)


class AssessmentNode:
    """The node of one bridge (module docstring).

    Parameters
    ----------
    zenoh_config : zenoh.Config
    bridge : str
    assessor : OnlineAssessor
    gauge_names : list of str
    out_dir : path
        Where <name>.mcap and <name>.rrd go (node.mcap and node.rrd by default; if either
        exists, node.1.mcap and node.1.rrd, and so on: nothing is overwritten).
    rerun : bool
        Log to Rerun (node.rrd, plus a viewer with ``spawn`` or ``serve``).
    queue_size, queue_block_s : int, float
        The bounded inbox between Zenoh's callbacks and the worker (:mod:`assess.io.inbox`):
        messages held at most, and how long a full inbox holds the publisher back before
        it drops a message (counted in the status as ``queue_dropped``).
    keep : int or None
        How many of the latest results, truths and latencies to keep in memory (None: all,
        for a finite stream such as a file; a long-running node keeps a bounded number).
    rotate_s : float or None
        Start a new MCAP file (node.1.mcap, ...) every ``rotate_s`` s of a live run; the
        .rrd view follows it (node.1.rrd, ...).
    fsync : str or float
        When the recording is forced onto the disk (:func:`assess.io.recording.fsync_policy`;
        the default, ``chunk``: every chunk closed, each second).
    """

    def __init__(self, zenoh_config, bridge: str, assessor: OnlineAssessor, gauge_names,
                 out_dir, rerun: bool = True, spawn: bool = False, serve: bool = False,
                 bind: str = "127.0.0.1", grpc_port: int = 9876, web_port: int = 9090,
                 status_every_s: float = 1.0, on_result=None, on_event=None,
                 name: str = "node", queue_size: int = 4096, queue_block_s: float = 1.0,
                 keep: int | None = None, rotate_s: float | None = None,
                 fsync: str | float = "chunk"):
        self.cfg, self.bridge, self.assessor = zenoh_config, bridge, assessor
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        from assess.io.recording import free_name

        # never over an earlier run's files (a restarted node: node.1.mcap, node.1.rrd, ...)
        self.mcap_path, rrd = free_name(self.out_dir / f"{name}.mcap",
                                        self.out_dir / f"{name}.rrd")
        self.rrd_path = rrd if rerun else None
        # every file of a live run, in order (with rotate_s: node.mcap, node.1.mcap, ... and
        # node.rrd, node.1.rrd, ...)
        self.mcap_paths = [self.mcap_path]
        self.rrd_paths = [self.rrd_path] if rerun else []
        # crossing numbers go on across restarts of the node in this folder: the next one is
        # kept beside the recordings (written before each assessment is published, so that a
        # killed node may skip a number, never repeat one), not found by reading back files
        # that grow to gigabytes
        self.next_path = self.out_dir / f"{name}.next-crossing"
        self.gauge_names = list(gauge_names)
        self.rerun_opts = dict(spawn=spawn, serve=serve, bind=bind, grpc_port=grpc_port,
                               web_port=web_port)
        self.status_every_s = status_every_s
        self.on_result, self.on_event = on_result, on_event
        self.rotate_s = rotate_s
        from assess.io.recording import fsync_policy

        self.fsync = fsync_policy(fsync)
        self.counters = NodeCounters()
        from assess.io.inbox import Inbox

        self.q = Inbox(queue_size, queue_block_s)
        self.stop_event = threading.Event()
        self.sensors_finished = threading.Event()
        # the latest `keep` of each (all with None): a node that runs for months stays flat
        # s, an event's last exit in -> its assessments out
        self.latencies: deque[float] = deque(maxlen=keep)
        self.compute_s: deque[float] = deque(maxlen=keep)
        self.lag_max_s = 0.0
        self.busy_s = 0.0
        self._exit_wall: dict[int, float] = {}
        self._dropped_reported = 0
        self.truths: deque = deque(maxlen=keep)
        self.results: deque[CrossingResult] = deque(maxlen=keep)
        self.not_assessed: deque = deque(maxlen=keep)  # NotAssessed, each also an event line
        self.crossings = 0  # assessed so far
        self.unheard = 0  # assessments published while no subscriber matched
        self._heard = True
        self.rejected_not_recorded = 0
        self._bucket = [REJECTED_BURST_BYTES, REJECTED_BURST_MSGS, None]  # bytes, msgs, t_ns
        self._tally: dict[str, int] = {}  # rejections since the last summary, by kind
        self._tally_from_ns: int | None = None

    # -- network callbacks: never block ---------------------------------------------------
    def _callback(self, stream):
        def cb(sample):
            self.q.put(stream, (stream, sample.payload.to_bytes(), time.time_ns(),
                                time.monotonic()))
        return cb

    def _alive(self, sample):
        kind = str(sample.kind).rsplit(".", 1)[-1]  # PUT (up) or DELETE (gone)
        self.q.put(ALIVE, (ALIVE, f"{kind} {sample.key_expr}".encode(),
                             time.time_ns(), time.monotonic()))

    # -- the worker ------------------------------------------------------------------------
    def run(self, seconds: float | None = None, crossings: int | None = None,
            until_finished: bool = True, ready: threading.Event | None = None) -> dict:
        """Run until ``seconds`` pass, ``crossings`` are assessed, the sensors report
        'finished' (with ``until_finished``) or :attr:`stop_event` is set.

        Parameters
        ----------
        seconds : float or None
        crossings : int or None
        until_finished : bool
            Stop once the sensors' status says 'finished' (and their last frame is in, or
            5 s have passed).
        ready : threading.Event or None
            Set once subscribed.

        Returns
        -------
        dict
            The summary (:meth:`summary`).
        """
        import zenoh

        from assess.io.meta import ask_meta
        from assess.io.recording import Recorder
        from assess.io.zenoh_session import declare_reliable_publisher, open_session

        self.assessor.crossing_base = _read_next(self.next_path)  # (live runs only)
        self.assessor.warm_up()  # the first crossing must not wait for the compiler

        rr = self._open_view()
        t_start = time.monotonic()
        with Recorder(self.mcap_path, metadata={"bridge": self.bridge, "process": "node"},
                      rotate_s=self.rotate_s, fsync=self.fsync,
                      siblings=(".rrd",) if self.rrd_path is not None else (),
                      on_rotate=self._rotate_view) as rec, open_session(self.cfg) as s:
            # the meta the sensors put when they start (a run can be over before a query of
            # a busy link is answered): kept for the file if no query answers first; declared
            # before the streams', so that sensors that wait for a strain subscriber find
            # this one declared too
            put_meta: list[bytes] = []
            subs = [s.declare_subscriber(key(self.bridge, META),
                                         lambda smp: put_meta.append(smp.payload.to_bytes()))]
            subs += [s.declare_subscriber(key(self.bridge, st), self._callback(st))
                     for st in SENSOR_STREAMS]
            alive = s.liveliness().declare_subscriber(key(self.bridge, ALIVE_SENSORS),
                                                      self._alive, history=True)
            token = s.liveliness().declare_token(key(self.bridge, ALIVE_NODE))
            enc = zenoh.Encoding.APPLICATION_PROTOBUF
            # the assessments through Zenoh's advanced publisher: numbered and cached, so
            # that a subscriber recovers what a lost link took (assess.io.zenoh_session); a
            # plain publisher on the same key, never put to, tells whether anyone listens
            pub_a = declare_reliable_publisher(s, key(self.bridge, ASSESSMENT), encoding=enc)
            self._match_a = s.declare_publisher(key(self.bridge, ASSESSMENT), encoding=enc)
            pub_s = s.declare_publisher(key(self.bridge, STATUS_NODE), encoding=enc)
            def ask():  # recorded, so that the file is self-describing
                # up to 2 s: a query no queryable matches returns at once, and a busy link
                # answers late (0.3 s lost the meta under load)
                data = ask_meta(s, self.bridge, 2.0)
                if data is not None:
                    rec.write(key(self.bridge, META), SCHEMAS[META], data, time.time_ns())
                return data is not None

            have_meta, next_ask = ask(), time.monotonic() + 1.0
            if ready is not None:
                ready.set()
            last_status = time.monotonic()
            done_at = None
            try:
                while not self.stop_event.is_set():
                    now = time.monotonic()
                    if not have_meta and put_meta:
                        rec.write(key(self.bridge, META), SCHEMAS[META], put_meta[0],
                                  time.time_ns())
                        have_meta = True
                    if not have_meta and now >= next_ask:  # until the sensors answer
                        have_meta, next_ask = ask(), now + 1.0
                    if seconds is not None and now - t_start >= seconds:
                        break
                    if crossings is not None and self.crossings >= crossings:
                        break
                    if done_at is not None and now >= done_at and self.q.empty() and (
                            self.counters.last_seq >= self.counters.sensors_last_frame
                            or now >= done_at + 5.0):  # the last frames may come after it
                        break
                    if now - last_status >= self.status_every_s:
                        self._status(pub_s, rec, "running")
                        last_status = now
                    try:
                        item = self.q.get(timeout=0.05)
                    except queue.Empty:
                        continue
                    if not have_meta and item[0] in (STRAIN, AXLES):  # sensors are up
                        have_meta, next_ask = ask(), time.monotonic() + 1.0
                    t0 = time.monotonic()
                    self._process(item, rec, pub_a)
                    self.busy_s += time.monotonic() - t0
                    if until_finished and self.sensors_finished.is_set() and done_at is None:
                        done_at = time.monotonic() + 0.5  # let the last messages in
            finally:
                for sub in subs:
                    sub.undeclare()
                if rec.error is None:  # (a failed recording stops the node: nothing to add)
                    if not have_meta and put_meta:
                        rec.write(key(self.bridge, META), SCHEMAS[META], put_meta[0],
                                  time.time_ns())
                    while not self.q.empty():  # what is already in is recorded and assessed
                        self._process(self.q.get_nowait(), rec, pub_a)
                    if done_at is not None:  # the sensors finished: nothing more will come
                        self._emit(self.assessor.finish(), rec, pub_a, time.monotonic())
                    self._status(pub_s, rec, "finished")
                alive.undeclare()
                token.undeclare()
                pub_a.undeclare()
                self._match_a.undeclare()
                pub_s.undeclare()
                if rr is not None:
                    self._close_view(rr)
        return self.summary(time.monotonic() - t_start)

    def _rotate_view(self, mcap_path, siblings) -> None:
        """The MCAP file rotated: the view goes on in the .rrd file of the same name."""
        self.mcap_paths.append(Path(mcap_path))
        if self.rr is not None and siblings:
            self.rrd_paths.append(Path(siblings[0]))
            self.rr.rotate(siblings[0])

    def _close_view(self, rr) -> None:
        """Close the Rerun log; a served web viewer is stopped with the node (its ports
        freed), a spawned desktop viewer is left for the user to close, and said so."""
        rr.close(stop_viewer=self.rerun_opts["serve"])
        if rr.viewer_running and self.on_event is not None:
            self.on_event(f"the Rerun viewer (process group {rr.viewer.pid}, "
                          f"{rr.url}) keeps running: close its window to stop it")

    def _open_view(self):
        self.rr = None
        if self.rrd_path is not None:
            from assess.io.rerun_log import RerunLog

            m = self.assessor.model
            self.rr = RerunLog("spanwise", self.gauge_names, m.gauge_x, m.beam.span,
                               path=self.rrd_path, recording_id=f"{self.bridge}-node",
                               **self.rerun_opts)
        return self.rr

    def run_offline(self, items, meta: bytes | None = None) -> dict:
        """The node without a network: every input and output goes to the MCAP file and the
        view as in :meth:`run` (the same per-message logic, so the same assessments).

        Parameters
        ----------
        items : iterable of (str, bytes, int)
            (stream, payload, t_ns) in recorded order; streams other than the sensors' are
            skipped.
        meta : bytes or None
            The BridgeMeta, recorded first.

        Returns
        -------
        dict
            The summary (:meth:`summary`).
        """
        from assess.io.recording import Recorder

        t_start = time.monotonic()
        rr = self._open_view()
        try:
            with Recorder(self.mcap_path, metadata={"bridge": self.bridge,
                                                    "process": "assess"},
                          fsync=self.fsync) as rec:
                if meta is not None:
                    rec.write(key(self.bridge, META), SCHEMAS[META], meta, 0)
                for stream, data, t_ns in items:
                    if stream not in SENSOR_STREAMS:
                        continue
                    t0 = time.monotonic()
                    self._process((stream, data, int(t_ns), t0), rec, None)
                    self.busy_s += time.monotonic() - t0
                self._emit(self.assessor.finish(), rec, None, time.monotonic())
                self._summarise_rejections(None, force=True)
        finally:
            if rr is not None:
                self._close_view(rr)
        return self.summary(time.monotonic() - t_start)

    def _process(self, item, rec, pub_a) -> None:
        """One message through :func:`~assess.estimation.ingest.ingest`, and its I/O."""
        stream, data, recv_ns, recv_mono = item
        self.lag_max_s = max(self.lag_max_s, time.monotonic() - recv_mono)
        t0 = time.monotonic()
        kinds_before = dict(self.counters.frames)
        out = ingest(self.assessor, self.counters, stream, data)
        rejected = out.record_as is not None and out.record_as.endswith(f"/{REJECTED}")
        if rejected:
            for k, v in self.counters.frames.items():
                if k != "ok" and v > kinds_before.get(k, 0):
                    self._tally[k] = self._tally.get(k, 0) + v - kinds_before.get(k, 0)
            if self._tally_from_ns is None:
                self._tally_from_ns = recv_ns
            out.events = [e for e in out.events if not e[0].startswith("rejected a ")]
        self._summarise_rejections(recv_ns)
        if rejected and not self._take(len(data), recv_ns):
            self.rejected_not_recorded += 1
        elif out.record_as is not None:
            topic = key(self.bridge, out.record_as)
            if out.schema is None:
                rec.write_raw(topic, data, recv_ns)
            else:
                rec.write(topic, out.schema, data, recv_ns)
        if out.truth is not None:
            self.truths.append(out.truth)
        if self.counters.sensors_finished:
            self.sensors_finished.set()
        if out.exit_ns is not None:  # the latency clock of the crossing it may end
            self._exit_wall[out.exit_ns] = recv_mono
            while len(self._exit_wall) > EXIT_CLOCKS:
                del self._exit_wall[next(iter(self._exit_wall))]
        if out.strain is not None and self.rr is not None:
            self.rr.strain(out.strain.times_ns(), out.strain.strain)
        for text, level in out.events:
            self._event(None, text, level)
        self._emit(out.results, rec, pub_a, t0)

    def _take(self, n_bytes: int, t_ns: int) -> bool:
        """Whether a rejected message of ``n_bytes`` may be recorded (a token bucket of
        bytes and messages per second, on the messages' own clock: the same offline)."""
        b = self._bucket
        if b[2] is not None:
            dt = max(t_ns - b[2], 0) * 1e-9
            b[0] = min(b[0] + dt * REJECTED_BYTES_PER_S, REJECTED_BURST_BYTES)
            b[1] = min(b[1] + dt * REJECTED_MSGS_PER_S, REJECTED_BURST_MSGS)
        b[2] = t_ns
        if b[0] < n_bytes or b[1] < 1:
            return False
        b[0] -= n_bytes
        b[1] -= 1
        return True

    def _summarise_rejections(self, t_ns: int | None, force: bool = False) -> None:
        """The rejections of the last interval as one event line (at most one a
        REJECTED_SUMMARY_S)."""
        if not self._tally or self._tally_from_ns is None:
            return
        span_s = (t_ns - self._tally_from_ns) * 1e-9 if t_ns is not None else 0.0
        if not force and span_s < REJECTED_SUMMARY_S:
            return
        n = sum(self._tally.values())
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(self._tally.items()))
        self._event(None, f"{n} message(s) rejected in the last {max(span_s, 0.0):.1f} s "
                          f"({kinds}; {self.counters.frames.rejected} so far, "
                          f"{self.rejected_not_recorded} not recorded)", "WARN")
        self._tally, self._tally_from_ns = {}, None

    def _emit(self, results, rec, pub_a, t0) -> None:
        for n in self.assessor.take_not_assessed():  # every vehicle accounted for
            self.not_assessed.append(n)
            self._event(to_ns(n.entry_s[0]) if n.entry_s.size else None, str(n), "WARN")
        if not results:
            return
        if pub_a is not None:  # live: the next number kept first (offline: a rerun of a
            # recording numbers as the live node did)
            _write_next(self.next_path, max(r.crossing for r in results) + 1)
        # published first, all of them (an event's latency ends with its last vehicle's),
        # then recorded and drawn
        payloads, stamps = [], []
        exits: dict[int, list[float]] = {}  # each event's vehicles' last exits, wall clock
        for r in results:
            self.compute_s.append(time.monotonic() - t0)
            payload = assessment_message(self.bridge, r)
            payloads.append(payload)
            if pub_a is not None:
                heard = self._match_a.matching_status.matching
                if not heard:  # counted in the status; said when it starts
                    self.unheard += 1
                    if self._heard:
                        from assess.io.zenoh_session import RELIABLE_CACHE

                        self._event(None, f"no subscriber of {key(self.bridge, ASSESSMENT)} "
                                          f"matched: from crossing {r.crossing} on no "
                                          f"recorder or tail hears the assessments as they "
                                          f"come (counted as assessments_unheard; the "
                                          f"latest {RELIABLE_CACHE} are kept for a "
                                          f"subscriber to recover)", "WARN")
                self._heard = heard
                pub_a.put(payload)
                stamps.append(time.time_ns())
            else:  # offline: the data's own clock, so that a rerun writes the same file
                stamps.append(to_ns(r.exit_s[-1]))
            t_exit = self._exit_wall.pop(exit_key(r), None)
            if t_exit is not None:
                exits.setdefault(r.event, []).append(t_exit)
        published = time.monotonic()
        for ts in exits.values():  # an event's latency: from its last axle leaving
            self.latencies.append(published - max(ts))
        for r, payload, now_ns in zip(results, payloads, stamps, strict=True):
            rec.write(key(self.bridge, ASSESSMENT), SCHEMAS[ASSESSMENT], payload, now_ns)
            self.results.append(r)
            self.crossings += 1
            if self.rr is not None:
                self.rr.crossing(r, to_ns)
            if self.on_result is not None:
                self.on_result(r)

    def _event(self, t_ns, text, level="WARN") -> None:
        log.info(text)
        if self.rr is not None:
            self.rr.event(t_ns, text, level)
        if self.on_event is not None:
            self.on_event(text)

    def _status(self, pub, rec, state) -> None:
        dropped = sum(self.q.dropped.values())
        if dropped > self._dropped_reported:
            self._event(None, f"inbox full: {dropped - self._dropped_reported} message(s) "
                              f"dropped ({dropped} so far)", "ERROR")
            self._dropped_reported = dropped
        self._summarise_rejections(time.time_ns(), force=True)
        c = self.counters.as_status() | {
            "rejected_not_recorded": self.rejected_not_recorded,
            "crossings": self.crossings, "assessments_unheard": self.unheard,
            **self.assessor.status(),
            **self.q.status(), "lag_max_us": int(self.lag_max_s * 1e6),
            "health_residual_permille": residual_health(
                self.results[-1] if self.results else None, self.assessor.noise_sd)}
        data = encode(SCHEMAS[STATUS], bridge=self.bridge, t_ns=time.time_ns(), process="node",
                      state=state, counter_names=list(c),
                      counter_values=[max(int(v), 0) for v in c.values()])
        pub.put(data)
        rec.write(key(self.bridge, STATUS_NODE), SCHEMAS[STATUS], data, time.time_ns())
        self.lag_max_s = 0.0

    def summary(self, wall_s: float) -> dict:
        """Crossings, wall and busy time, latencies, the counters, the files.

        Parameters
        ----------
        wall_s : float
            How long the run took, s.

        Returns
        -------
        dict
        """
        lat = np.array(self.latencies)
        return {"crossings": self.crossings, "wall_s": wall_s, "busy_s": self.busy_s,
                "latency_median_s": float(np.median(lat)) if lat.size else math.nan,
                "latency_p95_s": float(np.quantile(lat, 0.95)) if lat.size else math.nan,
                "latency_max_s": float(lat.max()) if lat.size else math.nan,
                "compute_median_s": float(np.median(self.compute_s)) if self.compute_s
                else math.nan,
                **self.counters.as_status(), "queue_dropped": sum(self.q.dropped.values()),
                "assessor": dict(self.assessor.counters),
                "mcap": str(self.mcap_path), "rrd": str(self.rrd_path) if self.rrd_path
                else None}


def _read_next(path: Path) -> int:
    """The next crossing number a node in this folder left (0: none, or unreadable)."""
    try:
        return max(int(path.read_text().strip()), 0)
    except (OSError, ValueError):
        return 0


def _write_next(path: Path, n: int) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(f"{n}\n")
    tmp.replace(path)  # whole or not at all
