"""Zenoh sessions for Spanwise: a mesh of loopback peers by default, never scouting.

The embedded default makes every process a Zenoh peer with explicit endpoints on 127.0.0.1
and multicast and gossip scouting off (Zenoh's own default would scout the network). The
sensors (or ``replay play``) listen on tcp/127.0.0.1:7447; the node listens on
tcp/127.0.0.1:7448 and connects to the sensors; the recorder and ``sensors tail`` connect to
both. Every publisher and each of its subscribers then share a link of their own, so no
message depends on a third process forwarding it: without gossip a Zenoh 1.x peer forwards
nothing between two others, and router-to-router forwarding was seen to lose a late
router's view of earlier subscriptions (docs/SENSORS.md, "Networking"). A peer opens
whether or not the endpoints it connects to are up and keeps trying them (``connect/retry``
below), so the processes start in any order and a restarted one is found again. A
configuration file (JSON5, Zenoh's format) points a process at routers elsewhere; scouting
stays off in every configuration this module opens, since endpoints are always explicit
here.

A stream where one lost message is a wrong answer (the assessments: one per crossing) goes
through Zenoh's advanced publisher and subscriber instead (:func:`declare_reliable_publisher`,
:func:`declare_reliable_subscriber`): the publisher numbers its messages, keeps the latest
:data:`RELIABLE_CACHE` of them and sends a heartbeat with its latest number every
:data:`HEARTBEAT_S`; a subscriber that sees a number skipped, or a heartbeat ahead of what it
has, asks the publisher's cache for what it missed, and one that finds the publisher (again:
a link restored, a late start) asks for its cache. A message published while a link is down,
or lost with it, thus reaches every subscriber once the link is back, in order and once.
"""

from __future__ import annotations

import json
import re
import socket
from pathlib import Path

import zenoh

from assess.errors import ConfigError

__all__ = ["DEFAULT_PORT", "HEARTBEAT_S", "NODE_PORT", "RELIABLE_CACHE",
           "declare_reliable_publisher", "declare_reliable_subscriber", "fill_template",
           "free_port", "make_config", "open_session", "run_router"]

DEFAULT_PORT = 7447  # the sensors' (or replay play's) listening port
NODE_PORT = 7448  # the node's
RELIABLE_CACHE = 1024  # messages a reliable publisher keeps for its subscribers to recover
HEARTBEAT_S = 0.5  # how often it says its latest message number, s


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now (for tests and examples)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_config(listen=(), connect=(), mode: str = "peer", config_file: str | None = None,
                lease_ms: int | None = 2000) -> zenoh.Config:
    """A Zenoh configuration with explicit endpoints and scouting off (a peer on its
    endpoints by default: module docstring)."""
    if config_file is not None:
        p = Path(config_file)
        if not p.exists():
            raise ConfigError(f"zenoh config {p}: not found")
        try:
            cfg = zenoh.Config.from_file(str(p))
        except Exception as exc:  # zenoh raises its own ZError
            raise ConfigError(f"zenoh config {p}: {exc}") from None
    else:
        cfg = zenoh.Config.from_json5(json.dumps({
            "mode": mode,
            "listen": {"endpoints": list(listen)},
            "connect": {"endpoints": list(connect)},
        }))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    if config_file is None:
        if lease_ms is not None:
            cfg.insert_json5("transport/link/tx/lease", str(int(lease_ms)))
        # a lost link is retried every 0.25 s, doubling up to 1 s (Zenoh's own: 1 s up to
        # 4 s, so ~3.5 s to reconnect on loopback instead of ~0.3 s), and an attempt that
        # gets no answer gives up after 2 s (not 10 s)
        cfg.insert_json5("connect/retry", "{period_init_ms: 250, period_max_ms: 1000, "
                                          "period_increase_factor: 2}")
        cfg.insert_json5("transport/unicast/open_timeout", "2000")
    return cfg


def open_session(cfg: zenoh.Config) -> zenoh.Session:
    try:
        return zenoh.open(cfg)
    except Exception as exc:
        raise ConfigError(f"zenoh: cannot open a session ({exc})") from None


def fill_template(template: str | Path, out: str | Path, **values) -> Path:
    """Write a copy of a configuration template with its @NAME@ placeholders filled."""
    text = Path(template).read_text()
    for k, v in values.items():
        text = text.replace(f"@{k}@", str(v))
    # (a placeholder is @NAME@ in capitals; Zenoh's own @-chunks such as @adv are not)
    code = "\n".join(line.split("//")[0] for line in text.splitlines())
    missing = sorted(set(re.findall(r"@([A-Z][A-Z0-9_]*)@", code)))
    if missing:
        raise ConfigError(f"zenoh template {template}: unfilled placeholder(s) {missing}")
    p = Path(out)
    p.write_text(text)
    return p


def run_router(cfg: zenoh.Config, stop) -> None:
    """Run a Zenoh router session until ``stop()`` returns True (polled every 0.1 s)."""
    import time

    with open_session(cfg):
        while not stop():
            time.sleep(0.1)


def declare_reliable_publisher(session: zenoh.Session, key_expr: str, encoding=None,
                               cache: int = RELIABLE_CACHE):
    """A publisher whose messages a subscriber of :func:`declare_reliable_subscriber`
    recovers after a lost link (module docstring): Zenoh's advanced publisher, numbering
    its messages, caching the latest ``cache``, a heartbeat every :data:`HEARTBEAT_S`,
    BLOCK congestion control. It has no matching status: ask a plain publisher declared on
    the same key for that."""
    from zenoh.ext import CacheConfig, MissDetectionConfig, declare_advanced_publisher

    return declare_advanced_publisher(
        session, key_expr, encoding=encoding,
        congestion_control=zenoh.CongestionControl.BLOCK,
        cache=CacheConfig(max_samples=cache),
        sample_miss_detection=MissDetectionConfig(heartbeat=HEARTBEAT_S),
        publisher_detection=True)


def declare_reliable_subscriber(session: zenoh.Session, key_expr: str, callback,
                                history: int | None = None):
    """A subscriber that recovers what a reliable publisher sent while the link was down
    (module docstring). On finding a publisher (at the start, and again once a lost link
    is back) it asks for that publisher's cache: all of it (``history`` None), or its
    latest ``history`` messages; a message already had is never delivered twice. Messages
    of a plain publisher on the same key are delivered as they come."""
    from zenoh.ext import HistoryConfig, RecoveryConfig, declare_advanced_subscriber

    hist = (HistoryConfig(detect_late_publishers=True) if history is None else
            HistoryConfig(detect_late_publishers=True, max_samples=int(history)))
    return declare_advanced_subscriber(session, key_expr, callback, history=hist,
                                       recovery=RecoveryConfig(heartbeat=True))
