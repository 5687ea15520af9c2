"""No assessment lost with a link: the node's assessments reach the recorder and a tail-like
subscriber across a link cut and restored, every crossing number once.

The sensors (the test) and the node share a direct loopback link; the recorder
(:func:`assess.io.recorder.record_bridge`) and a subscriber of the test reach the node
through a TCP proxy on loopback that the test cuts (every connection closed, new ones
refused: longer than the 2 s lease) and restores. The cut comes from the node's own thread
the moment it has published its second assessment (so that one is still on its way), and
lasts while the node assesses two more; the rest are assessed after the link is back.
Plain Zenoh publishers and subscribers lose the assessments in flight and those published
while cut; the node's advanced publisher (numbered, cached, a heartbeat) and the advanced
subscribers of the recorder and the test recover them.
"""

from __future__ import annotations

import threading
import time

import pytest
from test_link import CuttableProxy

from assess.estimation.ingest import assessor_for
from assess.io.recorder import record_bridge
from assess.io.recording import read_messages
from assess.io.zenoh_session import (
    declare_reliable_subscriber,
    free_port,
    make_config,
    open_session,
)
from assess.node import AssessmentNode
from assess.wire import decode, encode
from assess.wire.streams import key
from sensors.service import meta_message, stream_items

BRIDGE = "k1"
CROSSINGS = 6
CUT_AFTER = 2  # the link goes as the node publishes its second assessment...
CUT_UNTIL = 4  # ...and comes back once it has published its fourth (and the lease passed)
CUT_S = 3.5  # > the 2 s lease


def _matched(node) -> bool:
    """Whether any subscriber of the assessments is matched by the running node."""
    return node._match_a.matching_status.matching


def _until_truth(items, n):
    """The messages up to 0.5 s of strain after the n-th crossing's truth, and the rest."""
    truths = [i for i, it in enumerate(items) if it.stream == "truth"]
    t_end = items[truths[n - 1]].t_ns + 500_000_000
    return ([it for it in items if it.t_ns <= t_end], [it for it in items if it.t_ns > t_end])


@pytest.mark.timeout(240)
def test_no_assessment_lost_across_a_link_cut(tmp_path, make_bridge, as_sensors, wait_until):
    b, g, sim = make_bridge(BRIDGE, CROSSINGS, seed=12, min_gap_s=3.0)
    items = list(stream_items(sim))
    assert sum(it.stream == "truth" for it in items) == CROSSINGS
    first, rest = _until_truth(items, CUT_UNTIL)
    meta = meta_message(BRIDGE, b, g, "test")

    sensors_port, node_port = free_port(), free_port()
    heard: list[int] = []  # the crossing numbers the test's subscriber heard, in order
    events: list[tuple[float, str]] = []
    stop_rec, rec_ready = threading.Event(), threading.Event()
    box: dict = {}

    with CuttableProxy(node_port) as proxy:
        def on_result(r):  # the node's thread, just after it published r
            events.append((time.monotonic(), f"published {r.crossing}"))
            if r.crossing == CUT_AFTER - 1:
                proxy.cut()
                events.append((time.monotonic(), "cut"))

        a = assessor_for(b, g.positions, g.depth, g.sample_rate, 1.0, gauge_names=g.names)
        node = AssessmentNode(make_config(listen=[f"tcp/127.0.0.1:{node_port}"],
                                          connect=[f"tcp/127.0.0.1:{sensors_port}"]),
                              BRIDGE, a, list(g.names), tmp_path / "node", rerun=False,
                              on_result=on_result,
                              on_event=lambda text: events.append((time.monotonic(), text)))
        node_ready = threading.Event()

        def run_node():
            try:
                box["node"] = node.run(seconds=200, ready=node_ready)
            except BaseException as exc:  # reported by the main thread
                box["node_error"] = exc

        def run_recorder():
            try:
                box["rec"] = record_bridge(make_config(connect=[proxy.endpoint]), BRIDGE,
                                           tmp_path / "rec.mcap", seconds=200, stop=stop_rec,
                                           ready=rec_ready)
            except BaseException as exc:
                box["rec_error"] = exc

        th_node = threading.Thread(target=run_node, name="node", daemon=True)
        th_rec = threading.Thread(target=run_recorder, name="recorder", daemon=True)
        with open_session(make_config(listen=[f"tcp/127.0.0.1:{sensors_port}"])) as s_sens, \
                open_session(make_config(connect=[proxy.endpoint])) as s_tail:
            qbl, pubs = as_sensors(s_sens, BRIDGE, meta)
            sub = declare_reliable_subscriber(
                s_tail, key(BRIDGE, "assessment"),
                lambda smp: heard.append(decode("Assessment", smp.payload.to_bytes()).crossing))
            try:
                th_node.start()
                th_rec.start()
                assert node_ready.wait(30) and rec_ready.wait(30)
                assert wait_until(lambda: pubs["strain"].matching_status.matching
                                  and pubs["axles"].matching_status.matching, 20)
                assert wait_until(lambda: _matched(node), 20), \
                    "the recorder and the test never subscribed to the assessments"
                for it in first:  # the link is cut, by the node's thread, on the way
                    pubs[it.stream].put(it.data)
                assert wait_until(lambda: node.crossings >= CUT_UNTIL, 60), \
                    f"assessed {node.crossings}: {events}"
                t_cut = next(t for t, e in events if e == "cut")
                time.sleep(max(0.0, t_cut + CUT_S - time.monotonic()))
                assert not _matched(node), "a link got through the cut"
                unheard_while_cut = node.unheard
                proxy.restore()
                assert wait_until(lambda: _matched(node), 20), \
                    "no reconnection within 20 s"
                for it in rest:
                    pubs[it.stream].put(it.data)
                pubs["status"].put(encode("Status", bridge=BRIDGE, process="sensors",
                                          state="finished"))
                th_node.join(timeout=120)
                assert not th_node.is_alive(), "the node did not finish"
                assert "node_error" not in box, box["node_error"]
                assert wait_until(lambda: len(heard) >= CROSSINGS, 20), \
                    f"the test's subscriber heard {heard}; {events}"
                time.sleep(0.5)  # a duplicate, if any, would come now
            finally:
                node.stop_event.set()
                th_node.join(timeout=30)
                stop_rec.set()
                th_rec.join(timeout=30)
                sub.undeclare()
                for p in pubs.values():
                    p.undeclare()
                qbl.undeclare()
    assert not th_node.is_alive() and not th_rec.is_alive()
    assert "rec_error" not in box, box["rec_error"]

    assert node.crossings == CROSSINGS
    published = [r.crossing for r in node.results]
    assert published == list(range(CROSSINGS))
    # some were published with nobody matched (the cut), so the test is about them
    assert unheard_while_cut >= 1, events
    assert heard == published, f"heard {heard}; {events}"
    recorded = [decode("Assessment", d).crossing for t, _, _, d in
                read_messages(tmp_path / "rec.mcap") if t == key(BRIDGE, "assessment")]
    assert recorded == published, f"recorded {recorded}; {events}"
    assert box["rec"]["queue_dropped"] == 0
