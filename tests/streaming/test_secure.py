"""The documented secure deployment on loopback: a router with TLS, user/password
authentication and access control (examples/deploy). Only the bridge's sensor process may
publish its measurements; only the node may read them and publish assessments."""

import queue
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from assess.io.recording import read_messages
from assess.io.zenoh_session import (
    declare_reliable_publisher,
    declare_reliable_subscriber,
    fill_template,
    free_port,
    make_config,
    open_session,
)
from assess.wire import StrainBlock, decode, decode_strain, encode, encode_strain
from assess.wire.streams import key

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "examples" / "deploy"
EXE = str(Path(sys.executable).parent / "spanwise")

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


@pytest.fixture
def deployment(tmp_path):
    certs = tmp_path / "certs"
    subprocess.run(["bash", str(DEPLOY / "make_certs.sh"), str(certs)], check=True, timeout=60)
    users = tmp_path / "users.txt"
    users.write_text("router:router\nsensor-b9:s3cret\nnode-b9:n0de\nrecord-b9:rec0rd\n"
                     "intruder:bad\n")
    port = free_port()
    base = {"CERTS": certs, "PORT": port, "BRIDGE": "b9", "USERS": users}
    cfg = {"router": fill_template(DEPLOY / "router.json5", tmp_path / "router.json5", **base)}
    for who, pw in (("sensor-b9", "s3cret"), ("node-b9", "n0de"), ("record-b9", "rec0rd"),
                    ("intruder", "bad")):
        cfg[who] = fill_template(DEPLOY / "client.json5", tmp_path / f"{who}.json5", USER=who,
                                 PASSWORD=pw, **base)
    router = subprocess.Popen([EXE, "router", "--zenoh-config", str(cfg["router"])],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # the router is up once its TLS port accepts connections: a fixed pause was too short
    # on a loaded machine (the router's start-up alone can take seconds there)
    t_end = time.monotonic() + 30
    while time.monotonic() < t_end and router.poll() is None:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.1)
    yield cfg
    router.terminate()
    router.wait(timeout=10)



def test_tls_stream_reaches_the_node_and_no_one_else_can_inject(deployment, wait_until):
    node_q, intruder_q = queue.Queue(), queue.Queue()
    with open_session(make_config(config_file=str(deployment["node-b9"]))) as node, \
            open_session(make_config(config_file=str(deployment["intruder"]))) as intr:
        sub = node.declare_subscriber(key("b9", "strain"),
                                      lambda s: node_q.put(s.payload.to_bytes()))
        isub = intr.declare_subscriber(key("b9", "strain"),
                                       lambda s: intruder_q.put(s.payload.to_bytes()))
        time.sleep(0.5)
        intr.put(key("b9", "strain"), b"forged frame")  # denied at the router
        sensor = subprocess.run(
            [EXE, "sensors", "run", "--name", "b9", "--crossings", "1", "--road", "smooth",
             "--as-fast-as-possible", "--wait-subscriber", "10", "--zenoh-config",
             str(deployment["sensor-b9"])], capture_output=True, text=True, timeout=120)
        assert sensor.returncode == 0, sensor.stderr
        assert wait_until(lambda: node_q.qsize() > 10, 10), "the stream crosses the TLS link"
        time.sleep(0.5)
        frames = [node_q.get() for _ in range(node_q.qsize())]
        assert b"forged frame" not in frames
        seqs = [decode_strain(f).seq for f in frames]
        assert seqs == list(range(1, len(seqs) + 1))
        seen = [intruder_q.get() for _ in range(intruder_q.qsize())]
        # its own forged put reaches its own subscriber inside its session, nothing else
        assert seen in ([], [b"forged frame"]), "a peer without rights reads nothing"
        sub.undeclare()
        isub.undeclare()


def test_sensor_may_not_publish_assessments(deployment, wait_until):
    """The sensor's assessment is denied at the router, while the node's, through the same
    router to the same subscriber (the recorder's user, which may read everything), arrives:
    the subscription works, so the silence is the access control's."""
    q = queue.Queue()
    with open_session(make_config(config_file=str(deployment["record-b9"]))) as rec, \
            open_session(make_config(config_file=str(deployment["node-b9"]))) as node, \
            open_session(make_config(config_file=str(deployment["sensor-b9"]))) as sensor:
        sub = rec.declare_subscriber(key("b9", "assessment"),
                                     lambda s: q.put(s.payload.to_bytes()))
        time.sleep(0.5)
        sensor.put(key("b9", "assessment"), b"forged assessment")
        # the positive control, after the forged put on the same path to the subscriber
        assert wait_until(lambda: (node.put(key("b9", "assessment"), b"node's") or
                                   q.qsize() > 0), 10), "the node's own assessment arrives"
        time.sleep(0.5)
        got = [q.get() for _ in range(q.qsize())]
        assert b"node's" in got
        assert b"forged assessment" not in got
        sub.undeclare()


def test_the_recorder_recovers_the_node_s_assessments_under_access_control(deployment,
                                                                          wait_until):
    """The node's assessments are cached and recovered under the deployment's rules: put
    while no recorder listens, then asked for by the recorder's advanced subscriber (the
    same query and liveliness a restored link uses), they all arrive, in order; the
    sensor may not answer such a query with forged assessments."""
    got = []
    with open_session(make_config(config_file=str(deployment["node-b9"]))) as node, \
            open_session(make_config(config_file=str(deployment["sensor-b9"]))) as sensor:
        pub = declare_reliable_publisher(node, key("b9", "assessment"))
        forger = declare_reliable_publisher(sensor, key("b9", "assessment"))
        for i in range(3):
            pub.put(f"node's {i}".encode())
            forger.put(b"forged assessment")
        with open_session(make_config(config_file=str(deployment["record-b9"]))) as rec:
            sub = declare_reliable_subscriber(rec, key("b9", "assessment"),
                                              lambda s: got.append(s.payload.to_bytes()))
            assert wait_until(lambda: len(got) >= 3, 10), f"recovered {got}"
            time.sleep(0.5)
            sub.undeclare()
        forger.undeclare()
        pub.undeclare()
    assert got == [b"node's 0", b"node's 1", b"node's 2"]


def test_the_node_and_the_recorder_under_access_control(deployment, tmp_path):
    """The real node and recorder processes, each with its own user, while the sensors run:
    forged strain frames and assessments from a client without rights, an assessment from
    the sensor and a strain frame from the node (each denied by the router) reach neither
    the node nor the recording. Everything the sensors and the node publish does."""
    out = tmp_path / "node"
    errs = {n: (tmp_path / f"{n}.err").open("w") for n in ("node", "sensor")}
    node = subprocess.Popen([EXE, "node", "--name", "b9", "--zenoh-config",
                             str(deployment["node-b9"]), "--out", str(out), "--no-rerun",
                             "--meta-timeout", "60"],
                            stdout=subprocess.DEVNULL, stderr=errs["node"])
    rec_file = tmp_path / "rec.mcap"
    rec = subprocess.Popen([EXE, "record", "--name", "b9", "--zenoh-config",
                            str(deployment["record-b9"]), "--out", str(rec_file)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sensor = subprocess.Popen(
        [EXE, "sensors", "run", "--ideal", "--name", "b9", "--crossings", "2", "--road", "A",
         "--gauges", "5", "--speedup", "4", "--wait-subscriber", "30", "--zenoh-config",
         str(deployment["sensor-b9"])], stdout=subprocess.DEVNULL,
        stderr=errs["sensor"])
    forged = encode_strain(StrainBlock("b9", 7, 0, 1000.0, np.full((50, 5), 1e-3, np.float32)))
    fake = encode("Assessment", bridge="b9", crossing=99, fdaf=9.0)
    try:
        with open_session(make_config(config_file=str(deployment["intruder"]))) as intr, \
                open_session(make_config(config_file=str(deployment["sensor-b9"]))) as sen, \
                open_session(make_config(config_file=str(deployment["node-b9"]))) as nd:
            t_end = time.monotonic() + 20
            while time.monotonic() < t_end and sensor.poll() is None:
                intr.put(key("b9", "strain"), forged)
                intr.put(key("b9", "assessment"), fake)
                sen.put(key("b9", "assessment"), fake)
                nd.put(key("b9", "strain"), forged)
                time.sleep(0.2)
        assert sensor.wait(timeout=120) == 0, (tmp_path / "sensor.err").read_text()
        assert node.wait(timeout=60) == 0, (tmp_path / "node.err").read_text()  # as sensors end
        time.sleep(1.0)
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=30)
    finally:
        for p in (sensor, node, rec):
            if p.poll() is None:
                p.kill()
            p.wait()
        for f in errs.values():
            f.close()
    node_msgs = list(read_messages(out / "node.mcap"))
    rec_msgs = list(read_messages(rec_file))
    for msgs in (node_msgs, rec_msgs):
        seqs = [decode_strain(d).seq for t, _, _, d in msgs if t == "spanwise/b9/strain"]
        # the node subscribes once the sensors' meta has answered: it may start a few frames in
        assert seqs and seqs == list(range(seqs[0], seqs[0] + len(seqs))), \
            "exactly the sensor's frames, in order: no forged frame among them"
        assert not any(t.endswith("/rejected") for t, _, _, _ in msgs)
    assert decode_strain(next(d for t, _, _, d in rec_msgs if t.endswith("/strain"))).seq == 1
    node_status = [decode("Status", d) for t, _, _, d in node_msgs
                   if t == "spanwise/b9/status/node"]
    last = dict(zip(node_status[-1].counter_names, node_status[-1].counter_values,
                    strict=True))
    assert last["crossings"] == 2 and last["restarts"] == 0 and last["duplicates"] == 0
    assert last["frames_rejected"] == 0
    assessed = [decode("Assessment", d) for t, _, _, d in rec_msgs
                if t == "spanwise/b9/assessment"]
    assert [a.crossing for a in assessed] == [0, 1], "the node's assessments, none forged"
    assert all(a.fdaf < 2 for a in assessed)
    assert any(t == "spanwise/b9/status/record" for t, _, _, _ in rec_msgs), \
        "the recorder may publish its own status"
