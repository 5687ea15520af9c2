"""The Zenoh link lost and restored: the node reconnects by itself.

The test is the sensors (it plays a simulated bridge's messages itself). Between the two
Zenoh sessions sits a loopback TCP proxy the test can cut: every connection closed and new
ones refused for a few seconds (longer than the 2 s lease), then accepted again. One crossing
goes through before the cut, the frames of the gap between the crossings are put while the
link is down (so they are lost: the node counts them), the second crossing after Zenoh has
re-established the link on its own (``connect`` endpoints are retried in the background,
1, 2, 4, 4, ... s apart by default). Both directions: the node connects to the sensors, and
the sensors connect to the node; and a pulled cable (the proxy lets nothing through but
closes nothing), which only the 2 s lease detects.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest
import zenoh

from assess.estimation.ingest import NodeCounters, assessor_for, handle
from assess.io.recording import read_messages
from assess.io.zenoh_session import (
    declare_reliable_subscriber,
    free_port,
    make_config,
    open_session,
)
from assess.node import AssessmentNode
from assess.wire import decode, decode_strain, encode
from assess.wire.streams import key
from sensors.service import meta_message, stream_items

BRIDGE = "l1"
CUT_S = 3.5  # > the 2 s lease of make_config
LEASE_S = 2.0


class CuttableProxy:
    """A threaded TCP forwarder 127.0.0.1:port -> 127.0.0.1:target_port that can be cut.

    :meth:`cut` closes every forwarded connection and, until :meth:`restore`, refuses new
    ones (accepted and closed at once; the listening socket stays, so the port is never
    free for anyone else to take). With ``stall=True`` the cut is a pulled cable instead:
    connections stay open but nothing gets through (bytes are dropped), and new ones are
    accepted and left silent, so only the Zenoh lease can tell; :meth:`restore` then resets
    what was left open (as the far end would) and forwards again. Use as a context manager:
    every socket and thread is closed and joined on exit.
    """

    def __init__(self, target_port: int, stall: bool = False):
        self.target = ("127.0.0.1", target_port)
        self.stall = stall
        self._lsock = socket.socket()
        self._lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._lsock.bind(("127.0.0.1", 0))
        self._lsock.listen(16)
        self._lsock.settimeout(0.05)
        self.port = self._lsock.getsockname()[1]
        self._lock = threading.Lock()
        self._socks: set[socket.socket] = set()  # every open socket, forwarded or held
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()
        self._cut = threading.Event()
        self.accepted = 0  # connections forwarded
        self.refused_at: list[float] = []  # monotonic times of connections refused (held)
        self._acceptor = threading.Thread(target=self._accept_loop, name="proxy-accept",
                                          daemon=True)

    def __enter__(self):
        self._acceptor.start()
        return self

    def __exit__(self, exc_type, exc, tb):
        stopped = self.close()
        if exc_type is None:  # (never hide the test's own failure behind this one)
            assert stopped, "a proxy thread did not stop"

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def _start(self, target, *args):
        t = threading.Thread(target=target, args=args, name="proxy-pump", daemon=True)
        self._threads.append(t)
        t.start()

    def _accept_loop(self):
        while not self._stop.is_set():
            try:
                c, _ = self._lsock.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            c.settimeout(None)
            if self._cut.is_set():
                self.refused_at.append(time.monotonic())
                with self._lock:
                    held = self.stall and self._cut.is_set()
                    if held:  # a handshake into the void
                        self._socks.add(c)
                if held:
                    self._start(self._pump, c, None)
                else:
                    self._close(c)
                continue
            try:
                u = socket.create_connection(self.target, timeout=2.0)
            except OSError:  # nothing listens there (yet): the peer will retry
                self._close(c)
                continue
            u.settimeout(None)
            with self._lock:
                ok = not (self._cut.is_set() or self._stop.is_set())
                if ok:
                    self._socks |= {c, u}
                    self.accepted += 1
            if not ok:
                self._close(c)
                self._close(u)
                continue
            self._start(self._pump, c, u)
            self._start(self._pump, u, c)

    def _pump(self, a: socket.socket, b: socket.socket | None):
        try:
            while True:
                data = a.recv(65536)
                if not data:
                    break
                if b is not None and not (self.stall and self._cut.is_set()):
                    b.sendall(data)
        except OSError:
            pass
        finally:  # one direction ends: the connection ends
            self._close(a)
            if b is not None:
                self._close(b)

    def _close(self, s: socket.socket):
        with self._lock:
            self._socks.discard(s)
        try:
            s.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        s.close()

    def _close_all(self):
        with self._lock:
            socks = list(self._socks)
        for s in socks:
            self._close(s)

    def cut(self):
        """Close every connection and refuse new ones (or, stalled, let nothing through)
        until :meth:`restore`."""
        self._cut.set()
        if not self.stall:
            self._close_all()

    def restore(self):
        with self._lock:  # what is open now was left over from the cut
            self._cut.clear()
            stale = list(self._socks) if self.stall else []
        for s in stale:
            self._close(s)

    def close(self) -> bool:
        """Stop: every socket closed; True if every thread has ended."""
        self._stop.set()
        self._cut.set()
        self._close_all()
        self._acceptor.join(5)
        self._lsock.close()
        self._close_all()
        for t in self._threads:
            t.join(5)
        return not (self._acceptor.is_alive() or any(t.is_alive() for t in self._threads))


def _split(items):
    """The bridge's messages as (before the cut, put while cut, after): the first crossing
    with 0.5 s of strain after its last axle left, the frames of the gap that may be lost
    without touching either crossing's window, the second crossing from 1.5 s before its
    first axle arrives."""
    truths = [i for i, it in enumerate(items) if it.stream == "truth"]
    assert len(truths) == 2
    exit1 = items[truths[0]].t_ns
    entry2 = next(it.t_ns for it in items[truths[0] + 1:] if it.stream == "axles")
    a = [it for it in items if it.t_ns <= exit1 + 500_000_000]
    cut = [it for it in items if exit1 + 500_000_000 < it.t_ns < entry2 - 1_500_000_000]
    b = [it for it in items if it.t_ns >= entry2 - 1_500_000_000]
    assert len(a) + len(cut) + len(b) == len(items)
    assert cut and all(it.stream == "strain" for it in cut), "the gap holds only strain"
    return a, cut, b


def _offline(b, g, inputs):
    """The node's per-message logic over (stream, payload) pairs, without a network."""
    a = assessor_for(b, g.positions, g.depth, g.sample_rate, 1.0)
    c = NodeCounters()
    out = []
    for stream, data in inputs:
        out += handle(a, c, stream, data)
    return out


def _describe(r):
    e = r.estimate
    return (r.crossing, e.fdaf, e.daf, e.speed, e.gross_weight, len(r.entry_s),
            len(r.exit_s), float(r.entry_s[0]), float(r.exit_s[-1]))


@pytest.mark.timeout(180)
@pytest.mark.parametrize(("node_connects", "stall"), [(True, False), (False, False),
                                                      (True, True)],
                         ids=["node-connects", "sensors-connect", "node-connects-stalled"])
def test_the_link_lost_and_restored_the_node_reconnects_by_itself(tmp_path, node_connects,
                                                                   stall, record_property,
                                                                   make_bridge, wait_until):
    b, g, sim = make_bridge(BRIDGE, 2, seed=8, min_gap_s=5.0)
    _wait = wait_until
    items = list(stream_items(sim))
    before, while_cut, after = _split(items)
    meta = meta_message(BRIDGE, b, g, "test")
    a = assessor_for(b, g.positions, g.depth, g.sample_rate, 1.0)

    target = free_port()  # the side that listens; the other one connects through the proxy
    events: list[tuple[float, str]] = []
    node_box: dict = {}
    ready = threading.Event()
    t_start = time.monotonic()

    with CuttableProxy(target, stall=stall) as proxy:
        if node_connects:
            cfg_sensors = make_config(listen=[f"tcp/127.0.0.1:{target}"])
            cfg_node = make_config(connect=[proxy.endpoint])
        else:
            cfg_sensors = make_config(connect=[proxy.endpoint])
            cfg_node = make_config(listen=[f"tcp/127.0.0.1:{target}"])
        node = AssessmentNode(cfg_node, BRIDGE, a, list(g.names), tmp_path, rerun=False,
                              on_event=lambda text: events.append((time.monotonic(), text)),
                              on_result=lambda r: events.append((time.monotonic(),
                                                                 f"assessed {r.crossing}")))

        def run_node():
            try:
                node_box["summary"] = node.run(seconds=150, ready=ready)
            except BaseException as exc:  # reported by the main thread
                node_box["error"] = exc

        th = threading.Thread(target=run_node, name="node", daemon=True)
        try:
            if not node_connects:  # the listener first, so that nobody waits for a retry
                th.start()
                assert ready.wait(30), "the node did not start"
            with open_session(cfg_sensors) as s:
                heard: list[bytes] = []  # the node's assessments, as the sensors hear them
                token = s.liveliness().declare_token(key(BRIDGE, "alive/sensors"))
                qbl = s.declare_queryable(key(BRIDGE, "meta"),
                                          lambda q: q.reply(key(BRIDGE, "meta"), meta))

                def on_assessment(smp):
                    heard.append(smp.payload.to_bytes())
                    events.append((time.monotonic(), "sensors heard an assessment"))

                sub_a = declare_reliable_subscriber(s, key(BRIDGE, "assessment"),
                                                    on_assessment)
                node_alive = s.liveliness().declare_subscriber(
                    key(BRIDGE, "alive/node"),
                    lambda smp: events.append((time.monotonic(),
                                               f"node liveliness: {smp.kind}")),
                    history=True)
                pubs = {k: s.declare_publisher(key(BRIDGE, k),
                                               congestion_control=zenoh.CongestionControl.BLOCK)
                        for k in ("strain", "axles", "truth", "status")}
                try:
                    if node_connects:
                        th.start()
                        assert ready.wait(30), "the node did not start"

                    def matched():
                        return (pubs["strain"].matching_status.matching
                                and pubs["axles"].matching_status.matching)

                    def sensors_seen(kind, since):  # times the node logged the sensors' kind
                        return [t for t, e in events[since:]
                                if e.startswith("sensors liveliness") and kind in e]

                    assert _wait(matched, 20), "the node never subscribed"
                    n_links = proxy.accepted
                    for it in before:
                        pubs[it.stream].put(it.data)
                    assert _wait(lambda: len(node.results) >= 1, 30), \
                        "the first crossing was not assessed"
                    # (an assessment still on its way when the link goes is recovered once
                    # it is back: tests/reliability/test_assessments_kept.py; here the cut
                    # comes once it has arrived, so that its times are the link's alone)
                    assert _wait(lambda: len(heard) >= 1, 10), "the first assessment not heard"

                    # -- the link goes ----------------------------------------------------
                    n_events = len(events)
                    t_cut = time.monotonic()
                    proxy.cut()
                    assert _wait(lambda: sensors_seen("gone", n_events), LEASE_S + 5), \
                        "the node never saw the sensors go"
                    t_seen = sensors_seen("gone", n_events)[0]
                    assert _wait(lambda: not matched(), 5)
                    for it in while_cut:  # the sensors go on; nobody hears them
                        pubs[it.stream].put(it.data)
                    time.sleep(max(0.0, t_cut + CUT_S - time.monotonic()))
                    assert th.is_alive(), f"the node stopped while cut: {node_box}"
                    assert not matched(), "the proxy let a link through while cut"
                    refused = len(proxy.refused_at)

                    # -- the link comes back ----------------------------------------------
                    n_events = len(events)
                    t_restore = time.monotonic()
                    proxy.restore()
                    assert _wait(matched, 20), "no reconnection within 20 s"
                    reconnect_s = time.monotonic() - t_restore
                    assert _wait(lambda: sensors_seen("up", n_events), 10)
                    back_s = sensors_seen("up", n_events)[0] - t_restore
                    assert proxy.accepted > n_links, "a new connection carries the link"
                    for it in after:
                        pubs[it.stream].put(it.data)
                    pubs["status"].put(encode("Status", bridge=BRIDGE, process="sensors",
                                              state="finished"))
                    th.join(timeout=90)
                    assert not th.is_alive(), "the node did not finish"
                    assert "error" not in node_box, node_box.get("error")
                    assert _wait(lambda: len(heard) >= 2, 10), \
                        f"assessments heard {[decode('Assessment', d).crossing for d in heard]}" \
                        f", events {[(round(t - t_cut, 3), e) for t, e in events]}"
                    assessments = [decode("Assessment", d) for d in heard]
                finally:
                    node.stop_event.set()
                    th.join(timeout=30)
                    for p in pubs.values():
                        p.undeclare()
                    sub_a.undeclare()
                    node_alive.undeclare()
                    qbl.undeclare()
                    token.undeclare()
        finally:  # also when the sensors' session never opened
            node.stop_event.set()
            if th.ident is not None:
                th.join(timeout=30)
    assert not th.is_alive()

    summary = node_box["summary"]
    c = node.counters
    truths = [decode("Truth", it.data) for it in items if it.stream == "truth"]
    n_strain = sum(it.stream == "strain" for it in items)
    how = ("node connects" if node_connects else "sensors connect") + \
        (", cable pulled (stalled)" if stall else ", closed and refused")
    report = (
        f"[{how}] sensors' liveliness DELETE at the node {t_seen - t_cut:.3f} s after the "
        f"cut; {refused} connection attempt(s) refused (stalled: held) while cut "
        f"({CUT_S:g} s); publisher "
        f"matched again {reconnect_s:.3f} s after the proxy accepted again (the node saw "
        f"the sensors' PUT at {back_s:.3f} s); crossings {summary['crossings']}; frames ok "
        f"{c.frames['ok']}, lost {c.frames_lost} (put while cut {len(while_cut)}), "
        f"rejected {c.frames.rejected}, restarts {c.restarts}; missing samples "
        f"{a.counters['missing_samples']}; FDAF "
        f"{[round(r.estimate.fdaf, 4) for r in node.results]} vs truth "
        f"{[round(t.fdaf, 4) for t in truths]}; test {time.monotonic() - t_start:.1f} s")
    print("\n" + report)  # noqa: T201  the figures, for the record (pytest -s)
    record_property("reconnect_s", round(reconnect_s, 3))
    record_property("liveliness_delete_s", round(t_seen - t_cut, 3))
    record_property("link_report", report)

    # what the node recorded as its input, through the node's logic offline: the same
    # assessments bit for bit (so the live path added nothing of its own)
    msgs = list(read_messages(node.mcap_path))
    inputs = [(t.rsplit("/", 1)[-1], d) for t, _, _, d in msgs
              if t in (key(BRIDGE, "strain"), key(BRIDGE, "axles"))]
    offline = _offline(b, g, inputs)
    played = _offline(b, g, [(it.stream, it.data) for it in before + after])
    detail = (f"live {[_describe(r) for r in node.results]}, offline (recorded) "
              f"{[_describe(r) for r in offline]}, offline (played) "
              f"{[_describe(r) for r in played]}, summary {summary}")
    # the node kept running and assessed both crossings, each as well as without a cut
    assert len(node.results) == 2 == summary["crossings"], detail
    assert [_describe(r) for r in node.results] == [_describe(r) for r in offline], detail
    assert [_describe(r) for r in offline] == [_describe(r) for r in played], detail
    for r, tr in zip(node.results, truths, strict=True):
        assert r.estimate.fdaf == pytest.approx(tr.fdaf, abs=0.03), detail
    assert [m.fdaf for m in assessments] == [r.estimate.fdaf for r in node.results], \
        "both assessments reached the sensors' side, the second over the restored link"
    # counters: the frames put while cut are lost, nothing else went missing or wrong
    assert c.frames.rejected == 0 and c.restarts == 0
    assert c.frames_lost == len(while_cut)
    assert c.frames["ok"] == n_strain - len(while_cut)
    assert a.counters["missing_samples"] == sum(decode_strain(it.data).strain.shape[0]
                                                for it in while_cut)
    faults = {k: v for k, v in summary.items()
              if (k in ("frames_rejected", "restarts", "out_of_order", "duplicates",
                        "clock_jumps", "queue_dropped") or k.startswith("rejected_")) and v}
    faults |= {f"assessor {k}": v for k, v in a.counters.items()
               if k in ("restarts", "late_frames", "clock_resets", "failed_crossings",
                        "late_axles") and v}
    assert not faults, f"a lost link is no other fault: {faults}"
    assert c.axle_events == sum(it.stream == "axles" for it in items)
    assert len(node.truths) == 2
    # the sensors' liveliness as the node logged it: there, gone while cut, back
    alive = [e.split()[2] for _, e in events if e.startswith("sensors liveliness")]
    assert alive == ["up", "gone", "up"], events
    # and the node's, as the sensors saw it
    theirs = [e.rsplit(".", 1)[-1] for _, e in events if e.startswith("node liveliness")]
    assert theirs[:3] == ["PUT", "DELETE", "PUT"], events
    assert theirs[3:] in ([], ["DELETE"]), "then, maybe, the node's own end"
    # the node's status, recorded: the same counters
    status = [m for m in (decode("Status", d) for t, _, _, d in msgs
                          if t.startswith(key(BRIDGE, "status"))) if m.process == "node"]
    assert status and status[-1].state == "finished"
    last = dict(zip(status[-1].counter_names, status[-1].counter_values, strict=True))
    assert last["crossings"] == 2 and last["frames_lost"] == len(while_cut)
    assert last["frames_rejected"] == 0 and last["restarts"] == 0
    # How fast the link comes back and the DELETE is seen are wall-clock figures that a
    # loaded machine stretches: the test asserts only what load cannot fake (reconnected
    # by itself within the 20 s wait above, over a new connection; the stalled link's DELETE
    # within the LEASE_S + 5 s wait), and records the figures (record_property), which
    # `python benchmarks/timing.py` checks against their goals (docs/RELIABILITY.md).
    if stall:  # nothing closed: only the lease (2 s, keep-alive every 0.5 s) could tell, so
        # the DELETE cannot come early (load only ever delays it)
        assert t_seen - t_cut >= 1.0

