"""The live assessment node: one bridge's gauge stream in, each crossing's assessment out.

This is the one place that joins the network (Zenoh), the estimation, the recording (MCAP)
and the view (Rerun). The node

- subscribes to spanwise/<bridge>/strain, /axles, /truth and /status (the sensors' status;
  truth and status are recorded, never read by the estimator);
- feeds every frame and axle passage to an :class:`~assess.estimation.online.OnlineAssessor`,
  which assesses each crossing as soon as its last axle has left the span;
- publishes each crossing's Assessment on spanwise/<bridge>/assessment and its own Status
  (frames in, frames rejected and lost, restarts, lag, filter health) every second on
  spanwise/<bridge>/status/node, with a liveliness token spanwise/<bridge>/alive/node;
- writes every input and output to an MCAP file, flushed at least every second;
- logs strains, the moment along the span, the COP, the axles and the factors to Rerun.

Zenoh's callbacks only put the payload on a bounded inbox (:mod:`assess.io.inbox`: a full
one holds the publisher back, then drops and counts); one worker thread (the caller of
:meth:`AssessmentNode.run`) decodes, records, assesses and publishes. :func:`handle` is the
node's whole per-message logic and runs the same offline (a replayed recording gives the
same assessments).
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from assess.estimation.online import CrossingResult, OnlineAssessor
from assess.wire import FrameCounters, WireError, decode, decode_strain, encode

__all__ = ["AssessmentNode", "NodeCounters", "assessment_message", "handle"]

log = logging.getLogger(__name__)

STREAMS = ("strain", "axles", "truth", "status")


REORDER_FRAMES = 16  # how far back a frame may arrive and still count as late, not a restart


@dataclass
class NodeCounters:
    """What the node has seen: frames by outcome, gaps, restarts, clock faults, silent
    gauges."""

    frames: FrameCounters = field(default_factory=FrameCounters)
    frames_lost: int = 0  # by sequence-number gaps (less those that came late)
    restarts: int = 0  # the sensor's sequence went back
    out_of_order: int = 0  # frames that came after a later one (put back in their place)
    duplicates: int = 0  # a sequence number seen again (skipped: never counted twice)
    clock_jumps: int = 0  # consecutive frames whose times do not follow
    axle_events: int = 0
    silent_gauges: int = 0  # gauges with no finite sample in the last frame
    sensors_gone: int = 0  # the sensors' liveliness token went (process or link down)
    last_seq: int = 0
    last_t0_ns: int = 0
    last_frame_ns: float = 0.0
    last_axle_seq: int = 0
    strain_generation: int = 0  # the sensor's runs, as each stream's sequence shows them
    axle_generation: int = 0
    recent: set = field(default_factory=set)  # sequence numbers of the last frames

    def as_status(self) -> dict[str, int]:
        return {"frames_ok": self.frames["ok"], "frames_rejected": self.frames.rejected,
                **{f"rejected_{k}": v for k, v in self.frames.items() if k != "ok"},
                "frames_lost": self.frames_lost, "restarts": self.restarts,
                "out_of_order": self.out_of_order, "duplicates": self.duplicates,
                "clock_jumps": self.clock_jumps, "sensors_gone": self.sensors_gone,
                "axle_events": self.axle_events, "silent_gauges": self.silent_gauges}

    def sequence(self, b) -> str:
        """Place a strain frame in its sensor's sequence: 'next', 'restart', 'clock_jump',
        'late' (out of order) or 'duplicate'; counts it.

        The sequence number orders frames, the time stamps are checked against it: a frame
        of a sequence number already seen is a duplicate; one a little behind the last (at
        most REORDER_FRAMES) with the time its number implies came late; any other step
        back is a restarted sensor. Consecutive frames whose times do not follow by their
        length (two samples' tolerance) are a clock jump."""
        frame_ns = b.strain.shape[0] / b.sample_rate_hz * 1e9
        tol_ns = 2e9 / b.sample_rate_hz
        kind = "next"
        if self.last_seq:
            d = b.seq - self.last_seq
            expected = self.last_t0_ns + d * self.last_frame_ns
            if d <= 0 and b.seq in self.recent:
                self.duplicates += 1
                return "duplicate"
            if d < 0 and -d <= REORDER_FRAMES and abs(b.t0_ns - expected) <= tol_ns:
                self.out_of_order += 1
                self.frames_lost = max(self.frames_lost - 1, 0)  # counted lost: it came
                self.recent.add(b.seq)
                return "late"
            if d <= 0:
                self.restarts += 1
                self.strain_generation += 1
                self.recent.clear()
                kind = "restart"
            else:
                if d > 1 + b.dropped_before:
                    self.frames_lost += d - 1
                if (d == 1 and abs(b.t0_ns - expected) > tol_ns) or \
                        b.t0_ns < self.last_t0_ns + self.last_frame_ns - tol_ns:
                    self.clock_jumps += 1
                    kind = "clock_jump"
        self.last_seq, self.last_t0_ns, self.last_frame_ns = b.seq, b.t0_ns, frame_ns
        self.recent.add(b.seq)
        if len(self.recent) > 4 * REORDER_FRAMES:
            self.recent = {q for q in self.recent if q > b.seq - 2 * REORDER_FRAMES}
        return kind


def handle(assessor: OnlineAssessor, counters: NodeCounters, stream: str, data: bytes,
           on_strain=None) -> list[CrossingResult]:
    """One message of the bridge's streams through the assessment (pure: no I/O).

    A frame that cannot be decoded, or of the wrong shape, is counted and skipped; its
    place in the sensor's sequence (:meth:`NodeCounters.sequence`) is checked: a duplicate
    is skipped, a late frame goes back into its place, a restart starts a new record; lost
    frames and clock jumps become gaps or new records in the assessor.
    """
    if stream == "strain":
        try:
            b = decode_strain(data, assessor.n_gauges)
        except WireError as exc:
            counters.frames.reject(exc)
            return []
        counters.frames["ok"] += 1
        if counters.sequence(b) == "duplicate":
            return []
        silent = ~np.isfinite(b.strain).any(axis=0)
        counters.silent_gauges = int(silent.sum())
        if on_strain is not None:
            on_strain(b)
        return assessor.add_strain(b.t0_ns * 1e-9, b.strain, counters.strain_generation)
    if stream == "axles":
        try:
            m = decode("AxleEvent", data)
        except WireError as exc:
            counters.frames.reject(exc)
            return []
        counters.axle_events += 1
        if counters.last_axle_seq and m.seq <= counters.last_axle_seq:
            counters.axle_generation += 1  # the sensor restarted: its numbering too
        counters.last_axle_seq = m.seq
        try:
            return assessor.add_axle(m.t_ns * 1e-9, m.detector, counters.axle_generation)
        except ValueError:
            counters.frames.reject(WireError("detector", f"detector {m.detector!r}"))
            return []
    return []


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


def assessment_message(bridge: str, r: CrossingResult) -> bytes:
    """The Assessment protobuf of one crossing (with the characteristic values so far)."""
    e = r.estimate
    ch = r.characteristic
    return encode("Assessment", bridge=bridge, crossing=r.crossing,
                  t_first_entry_ns=_ns(r.entry_s[0]), t_last_exit_ns=_ns(r.exit_s[-1]),
                  t_max_ns=_ns(e.time_of_max), detection=r.detection, speed_ms=e.speed,
                  axle_offsets_m=e.axle_offsets.tolist(), axle_loads_N=e.static_loads.tolist(),
                  gvw_N=e.gross_weight, gvw_sd_N=e.gross_weight_sd, daf=e.daf, daf_sd=e.daf_sd,
                  fdaf=e.fdaf, fdaf_sd=e.fdaf_sd, cop_m=e.cop, cop_low_m=e.cop_interval[0],
                  cop_high_m=e.cop_interval[1], safety_coefficient=e.safety_coefficient,
                  safety_sd=e.safety_sd, static_cop_m=e.static_cop, max_total_Nm=e.max_total,
                  static_max_mid_Nm=e.static_max_mid, force_sd_N=e.force_sd,
                  residual_rms=e.residual_rms, characteristic_names=list(ch),
                  characteristic_values=[c.value for c in ch.values()],
                  characteristic_low=[c.low for c in ch.values()],
                  characteristic_high=[c.high for c in ch.values()])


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
        Start a new MCAP file (node.1.mcap, ...) every ``rotate_s`` s of a live run.
    """

    def __init__(self, zenoh_config, bridge: str, assessor: OnlineAssessor, gauge_names,
                 out_dir, rerun: bool = True, spawn: bool = False, serve: bool = False,
                 bind: str = "127.0.0.1", grpc_port: int = 9876, web_port: int = 9090,
                 status_every_s: float = 1.0, on_result=None, on_event=None,
                 name: str = "node", queue_size: int = 4096, queue_block_s: float = 1.0,
                 keep: int | None = None, rotate_s: float | None = None):
        self.cfg, self.bridge, self.assessor = zenoh_config, bridge, assessor
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        from assess.io.recording import free_name

        # never over an earlier run's files (a restarted node: node.1.mcap, node.1.rrd, ...)
        self.mcap_path, rrd = free_name(self.out_dir / f"{name}.mcap",
                                        self.out_dir / f"{name}.rrd")
        self.rrd_path = rrd if rerun else None
        self.gauge_names = list(gauge_names)
        self.rerun_opts = dict(spawn=spawn, serve=serve, bind=bind, grpc_port=grpc_port,
                               web_port=web_port)
        self.status_every_s = status_every_s
        self.on_result, self.on_event = on_result, on_event
        self.rotate_s = rotate_s
        self.counters = NodeCounters()
        from assess.io.inbox import Inbox

        self.q = Inbox(queue_size, queue_block_s)
        self.stop_event = threading.Event()
        self.sensors_finished = threading.Event()
        # the latest `keep` of each (all with None): a node that runs for months stays flat
        self.latencies: deque[float] = deque(maxlen=keep)  # s, last exit in -> assessment out
        self.compute_s: deque[float] = deque(maxlen=keep)
        self.lag_max_s = 0.0
        self.busy_s = 0.0
        self._exit_wall: dict[int, float] = {}
        self._dropped_reported = 0
        self._last_published = 0  # the sensors' last frame number, when they have finished
        self.truths: deque = deque(maxlen=keep)
        self.results: deque[CrossingResult] = deque(maxlen=keep)
        self.crossings = 0  # assessed so far

    # -- network callbacks: never block ---------------------------------------------------
    def _callback(self, stream):
        def cb(sample):
            self.q.put(stream, (stream, sample.payload.to_bytes(), time.time_ns(),
                                time.monotonic()))
        return cb

    def _alive(self, sample):
        kind = str(sample.kind).rsplit(".", 1)[-1]  # PUT (up) or DELETE (gone)
        self.q.put("alive", ("alive", f"{kind} {sample.key_expr}".encode(),
                             time.time_ns(), time.monotonic()))

    # -- the worker ------------------------------------------------------------------------
    def run(self, seconds: float | None = None, crossings: int | None = None,
            until_finished: bool = True, ready: threading.Event | None = None) -> dict:
        """Run until ``seconds`` pass, ``crossings`` are assessed, the sensors report
        'finished' (with ``until_finished``) or :attr:`stop_event` is set. Returns the
        summary (counters, crossings, latencies)."""
        import zenoh

        from assess.io.recording import Recorder
        from assess.io.zenoh_session import key, open_session

        rr = self._open_view()
        t_start = time.monotonic()
        with Recorder(self.mcap_path, metadata={"bridge": self.bridge, "process": "node"},
                      rotate_s=self.rotate_s) as rec, open_session(self.cfg) as s:
            subs = [s.declare_subscriber(key(self.bridge, st), self._callback(st))
                    for st in STREAMS]
            alive = s.liveliness().declare_subscriber(key(self.bridge, "alive/sensors"),
                                                      self._alive, history=True)
            token = s.liveliness().declare_token(key(self.bridge, "alive/node"))
            enc = zenoh.Encoding.APPLICATION_PROTOBUF
            pub_a = s.declare_publisher(key(self.bridge, "assessment"), encoding=enc,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
            pub_s = s.declare_publisher(key(self.bridge, "status/node"), encoding=enc)
            def ask_meta():  # recorded, so that the file is self-describing
                for r in s.get(key(self.bridge, "meta"), timeout=0.3):
                    if r.ok:
                        rec.write(key(self.bridge, "meta"), "BridgeMeta",
                                  r.ok.payload.to_bytes(), time.time_ns())
                        return True
                return False

            have_meta, next_ask = ask_meta(), time.monotonic() + 1.0
            if ready is not None:
                ready.set()
            last_status = time.monotonic()
            done_at = None
            try:
                while not self.stop_event.is_set():
                    now = time.monotonic()
                    if not have_meta and now >= next_ask:  # until the sensors answer
                        have_meta, next_ask = ask_meta(), now + 1.0
                    if seconds is not None and now - t_start >= seconds:
                        break
                    if crossings is not None and self.crossings >= crossings:
                        break
                    if done_at is not None and now >= done_at and self.q.empty() and (
                            self.counters.last_seq >= self._last_published
                            or now >= done_at + 5.0):  # the last frames may come after it
                        break
                    if now - last_status >= self.status_every_s:
                        self._status(pub_s, rec, "running")
                        last_status = now
                    try:
                        item = self.q.get(timeout=0.05)
                    except queue.Empty:
                        continue
                    if not have_meta and item[0] in ("strain", "axles"):  # sensors are up
                        have_meta, next_ask = ask_meta(), time.monotonic() + 1.0
                    t0 = time.monotonic()
                    self._process(item, rec, pub_a)
                    self.busy_s += time.monotonic() - t0
                    if until_finished and self.sensors_finished.is_set() and done_at is None:
                        done_at = time.monotonic() + 0.5  # let the last messages in
            finally:
                for sub in subs:
                    sub.undeclare()
                if rec.error is None:  # (a failed recording stops the node: nothing to add)
                    while not self.q.empty():  # what is already in is recorded and assessed
                        self._process(self.q.get_nowait(), rec, pub_a)
                    if done_at is not None:  # the sensors finished: nothing more will come
                        self._emit(self.assessor.finish(), rec, pub_a, time.monotonic())
                    self._status(pub_s, rec, "finished")
                alive.undeclare()
                token.undeclare()
                pub_a.undeclare()
                pub_s.undeclare()
                if rr is not None:
                    rr.close()
        return self.summary(time.monotonic() - t_start)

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
        """The node without a network: ``items`` are (stream, payload, t_ns) in recorded
        order; every input and output goes to the MCAP file and the view as in :meth:`run`
        (the same per-message logic, so the same assessments)."""
        from assess.io.recording import Recorder
        from assess.io.zenoh_session import key

        t_start = time.monotonic()
        rr = self._open_view()
        try:
            with Recorder(self.mcap_path, metadata={"bridge": self.bridge,
                                                    "process": "assess"}) as rec:
                if meta is not None:
                    rec.write(key(self.bridge, "meta"), "BridgeMeta", meta, 0)
                for stream, data, t_ns in items:
                    if stream not in STREAMS:
                        continue
                    t0 = time.monotonic()
                    self._process((stream, data, int(t_ns), t0), rec, None)
                    self.busy_s += time.monotonic() - t0
                self._emit(self.assessor.finish(), rec, None, time.monotonic())
        finally:
            if rr is not None:
                rr.close()
        return self.summary(time.monotonic() - t_start)

    def _process(self, item, rec, pub_a) -> None:
        from assess.io.zenoh_session import key

        stream, data, recv_ns, recv_mono = item
        self.lag_max_s = max(self.lag_max_s, time.monotonic() - recv_mono)
        if stream == "alive":
            text = data.decode()
            if "DELETE" in text:
                self.counters.sensors_gone += 1
            self._event(None, f"sensors liveliness: {text}", "INFO" if "PUT" in text
                        else "WARN")
            return
        topic = key(self.bridge, stream)
        name = {"strain": "StrainFrame", "axles": "AxleEvent", "truth": "Truth",
                "status": "Status"}[stream]
        rejected_before = self.counters.frames.rejected
        c = self.counters
        before = (c.restarts, c.out_of_order, c.duplicates, c.clock_jumps)
        silent_before = self.counters.silent_gauges
        if stream == "status":
            try:
                m = decode("Status", data)
                if m.process == "sensors" and m.state == "finished":
                    # its strain count is the last frame's number: wait for that frame too
                    # (streams are not ordered with each other through a busy router)
                    sent = dict(zip(m.counter_names, m.counter_values, strict=False))
                    self._last_published = int(sent.get("strain", 0))
                    self.sensors_finished.set()
            except WireError as exc:
                self.counters.frames.reject(exc)
        elif stream == "truth":
            try:
                self.truths.append(decode("Truth", data))
            except WireError as exc:
                self.counters.frames.reject(exc)
        elif stream == "axles":
            try:
                m = decode("AxleEvent", data)
                if m.detector == "exit":
                    self._exit_wall[_ns(m.t_ns * 1e-9)] = recv_mono
                    while len(self._exit_wall) > 256:  # exits of earlier axles, or failed ones
                        del self._exit_wall[next(iter(self._exit_wall))]
            except WireError:
                pass
        t0 = time.monotonic()
        results = handle(self.assessor, self.counters, stream, data,
                         on_strain=self._log_strain if self.rr is not None else None)
        bad = self.counters.frames.rejected > rejected_before
        # every input is recorded; one that does not decode goes to a channel of its own
        if bad:
            rec.write_raw(topic + "/rejected", data, recv_ns)
        else:
            rec.write(topic, name, data, recv_ns)
        if bad:
            self._event(None, f"rejected a {stream} message ({self.counters.frames.rejected}"
                              f" so far)")
        for n_before, n, text in zip(before, (c.restarts, c.out_of_order, c.duplicates,
                                              c.clock_jumps), (
                "sensor restarted: the strain record starts again",
                "a strain frame came out of order (put back in its place)",
                "a strain frame came twice (the repeat skipped)",
                "the sensor's clock jumped between consecutive frames"), strict=True):
            if n > n_before:
                self._event(None, f"{text} ({n} so far)")
        if self.counters.silent_gauges and self.counters.silent_gauges != silent_before:
            self._event(None, f"{self.counters.silent_gauges} gauge(s) silent")
        self._emit(results, rec, pub_a, t0)

    def _emit(self, results, rec, pub_a, t0) -> None:
        from assess.io.zenoh_session import key

        for r in results:
            self.compute_s.append(time.monotonic() - t0)
            payload = assessment_message(self.bridge, r)
            if pub_a is not None:
                pub_a.put(payload)
                now_ns = time.time_ns()
            else:  # offline: the data's own clock, so that a rerun writes the same file
                now_ns = _ns(r.exit_s[-1])
            rec.write(key(self.bridge, "assessment"), "Assessment", payload, now_ns)
            t_exit = self._exit_wall.pop(_ns(r.exit_s[-1]), None)
            if t_exit is not None:
                self.latencies.append(time.monotonic() - t_exit)
            self.results.append(r)
            self.crossings += 1
            if self.rr is not None:
                self.rr.crossing(r, _ns)
            if self.on_result is not None:
                self.on_result(r)

    def _log_strain(self, b) -> None:
        self.rr.strain(b.times_ns(), b.strain)

    def _event(self, t_ns, text, level="WARN") -> None:
        log.info(text)
        if self.rr is not None:
            self.rr.event(t_ns, text, level)
        if self.on_event is not None:
            self.on_event(text)

    def _status(self, pub, rec, state) -> None:
        from assess.io.zenoh_session import key

        dropped = sum(self.q.dropped.values())
        if dropped > self._dropped_reported:
            self._event(None, f"inbox full: {dropped - self._dropped_reported} message(s) "
                              f"dropped ({dropped} so far)", "ERROR")
            self._dropped_reported = dropped
        c = self.counters.as_status() | {
            "crossings": self.crossings,
            "failed_crossings": self.assessor.counters["failed_crossings"],
            "missing_samples": self.assessor.counters["missing_samples"],
            **self.q.status(), "lag_max_us": int(self.lag_max_s * 1e6),
            "health_residual_permille": self._health()}
        data = encode("Status", bridge=self.bridge, t_ns=time.time_ns(), process="node",
                      state=state, counter_names=list(c),
                      counter_values=[max(int(v), 0) for v in c.values()])
        pub.put(data)
        rec.write(key(self.bridge, "status/node"), "Status", data, time.time_ns())
        self.lag_max_s = 0.0

    def _health(self) -> int:
        """RMS of the last crossing's strain residual over the noise level, per mille
        (about 1000 when the model explains the strains down to the noise)."""
        if not self.results:
            return 0
        e = self.results[-1].estimate
        # the residual is of block means of `decimate` samples: its noise is sd / sqrt(4)
        v = e.residual_rms / (self.assessor.noise_sd / 2.0)
        return int(1000 * v) if math.isfinite(v) else 0

    def summary(self, wall_s: float) -> dict:
        lat = np.array(self.latencies)
        return {"crossings": self.crossings, "wall_s": wall_s, "busy_s": self.busy_s,
                "latency_median_s": float(np.median(lat)) if lat.size else math.nan,
                "latency_max_s": float(lat.max()) if lat.size else math.nan,
                "compute_median_s": float(np.median(self.compute_s)) if self.compute_s
                else math.nan,
                **self.counters.as_status(), "queue_dropped": sum(self.q.dropped.values()),
                "assessor": dict(self.assessor.counters),
                "mcap": str(self.mcap_path), "rrd": str(self.rrd_path) if self.rrd_path
                else None}


def query_meta(zenoh_config, bridge: str, timeout_s: float = 10.0):
    """The bridge's BridgeMeta from its sensors' queryable, or None after ``timeout_s``."""
    from assess.io.zenoh_session import key, open_session

    t_end = time.monotonic() + timeout_s
    with open_session(zenoh_config) as s:
        while True:
            for r in s.get(key(bridge, "meta"), timeout=min(1.0, max(timeout_s, 0.1))):
                if r.ok:
                    try:
                        return decode("BridgeMeta", r.ok.payload.to_bytes())
                    except WireError:
                        return None
            if time.monotonic() >= t_end:
                return None
            time.sleep(0.2)


def assessor_for(beam, gauge_x, depth: float, sample_rate: float, noise_ue: float,
                 detectors: bool = True) -> OnlineAssessor:
    """The assessor of a bridge: its beam, gauge sections (m) and depth (m), rate (Hz) and
    the strain noise (microstrain RMS)."""
    from assess.errors import ConfigError
    from assess.estimation.statespace import EstimatorModel

    xs = tuple(float(x) for x in gauge_x)
    if not xs:
        raise ConfigError("gauges: none given (at least 1 section in 0..L, m)")
    bad = [x for x in xs if not 0.0 < x < beam.span]
    if bad:
        raise ConfigError(f"gauge x = {bad[0]:g} m: must lie inside the span (0, "
                          f"{beam.span:g}) m")
    if not depth > 0:
        raise ConfigError(f"gauge depth = {depth!r} m: must be > 0 (below the neutral axis)")
    if not noise_ue > 0:
        raise ConfigError(f"noise = {noise_ue!r} microstrain: must be > 0")
    model = EstimatorModel(beam, xs, float(depth))
    return OnlineAssessor(model, sample_rate, noise_ue * 1e-6, detectors=detectors)
