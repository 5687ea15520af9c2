"""The Rerun web viewer of `--serve`: it answers on 127.0.0.1 and binds nothing else."""

import time
import urllib.request

from assess.io.rerun_log import RerunLog
from assess.io.zenoh_session import free_port


def _listening(port):
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    out = []
    for f in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(f) as fh:
                lines = fh.read().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            local, state = ln.split()[1], ln.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":
                out.append(addr)
    return out


def test_serve_binds_loopback_only(tmp_path):
    grpc, web = free_port(), free_port()
    view = RerunLog("t", ["g1"], [12.5], 25.0, path=tmp_path / "v.rrd", serve=True,
                    grpc_port=grpc, web_port=web)
    try:
        ok = False
        for _ in range(100):
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=1) as r:
                    ok = r.status == 200
                    break
            except OSError:
                time.sleep(0.1)
        assert ok, "the web viewer answers on 127.0.0.1"
        for port in (grpc, web):
            addrs = _listening(port)
            assert addrs, f"something listens on {port}"
            assert all(a == "0100007F" for a in addrs), f"port {port} bound beyond loopback"
        assert view.url == f"rerun+http://127.0.0.1:{grpc}/proxy"
    finally:
        view.close(stop_viewer=True)
