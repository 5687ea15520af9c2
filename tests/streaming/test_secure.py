"""The documented secure deployment on loopback: a router with TLS, user/password
authentication and access control (examples/deploy). Only the bridge's sensor process may
publish its measurements; only the node may read them and publish assessments."""

import queue
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from assess.io.zenoh_session import fill_template, free_port, key, make_config, open_session
from assess.wire import decode_strain

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "examples" / "deploy"
EXE = str(Path(sys.executable).parent / "spanwise")

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


@pytest.fixture
def deployment(tmp_path):
    certs = tmp_path / "certs"
    subprocess.run(["bash", str(DEPLOY / "make_certs.sh"), str(certs)], check=True, timeout=60)
    users = tmp_path / "users.txt"
    users.write_text("router:router\nsensor-b9:s3cret\nnode-b9:n0de\nintruder:bad\n")
    port = free_port()
    base = {"CERTS": certs, "PORT": port, "BRIDGE": "b9", "USERS": users}
    cfg = {"router": fill_template(DEPLOY / "router.json5", tmp_path / "router.json5", **base)}
    for who, pw in (("sensor-b9", "s3cret"), ("node-b9", "n0de"), ("intruder", "bad")):
        cfg[who] = fill_template(DEPLOY / "client.json5", tmp_path / f"{who}.json5", USER=who,
                                 PASSWORD=pw, **base)
    router = subprocess.Popen([EXE, "router", "--zenoh-config", str(cfg["router"])],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)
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


def test_sensor_may_not_publish_assessments(deployment):
    q = queue.Queue()
    with open_session(make_config(config_file=str(deployment["node-b9"]))) as node, \
            open_session(make_config(config_file=str(deployment["sensor-b9"]))) as sensor:
        sub = node.declare_subscriber(key("b9", "assessment"), lambda s: q.put(1))
        time.sleep(0.5)
        sensor.put(key("b9", "assessment"), b"forged assessment")
        time.sleep(0.5)
        assert q.qsize() == 0
        sub.undeclare()
