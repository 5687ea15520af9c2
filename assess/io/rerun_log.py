"""The node's view in Rerun: gauge strains, the moment along the span, the COP, the axles, and
the per-crossing factors as time series.

Entities (timeline ``time``: the data's own clock, integer ns; ``crossing``: a sequence):

    gauges/raw         measured strain of every gauge, µε (one series per gauge)
    gauges/filtered    the filter's fitted strain over each crossing, µε
    span/moment        M(x) at the instant of the crossing's maximum, kN m (a line)
    span/envelope      max over the crossing of M(x, t), kN m (a line)
    span/cop           the COP and the maximum, with its interval as a label
    span/axles         the axles where they were at the maximum
    span/gauges        the gauge sections (static)
    span/gauge_state   the gauge sections at each crossing, green if its estimate used the
                       gauge, red (labelled with why) if it set the gauge aside
    crossing/daf, crossing/fdaf, crossing/safety_coefficient, crossing/gross_weight_kN
    quality/text       each crossing's quality, one text entry (WARN when flagged: a gauge
                       set aside or a model misfit; INFO when ok)
    quality/gauges/<name>      1 if the crossing's estimate used the gauge, 0 if set aside
    quality/residual_health    the used gauges' RMS residual over their expected noise
    events             text log (restarts, bad frames, silent gauges)

With the node's MCAP file, the .rrd file rotates (:meth:`RerunLog.rotate`: node.rrd,
node.1.rrd, ... beside node.mcap, node.1.mcap, ...); every crossing is in one of them.

Logging uses ``send_columns`` for sample data (per-sample ``log`` calls cost about 0.1 ms
each, too slow for 16 gauges at 1 kHz), the raw strain in batches of ``RAW_BATCH_S`` of data
(a call per frame of 50 samples cost about as much as the assessment of the frame; a batch
goes out before each crossing, rotation and the end, so the view lags the data by at most
that). Analytics are switched off before the first use.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

# the vehicles of an event on the span view, in order of entry
_VEHICLE_COLOURS = ((30, 110, 220), (230, 120, 20), (40, 160, 60), (170, 50, 170), (200, 40, 40))

__all__ = ["RAW_BATCH_S", "RerunLog", "analytics_off", "group_processes", "stop_group"]

RAW_BATCH_S = 0.5  # s of raw strain sent to Rerun at once


def analytics_off() -> None:
    """Make sure Rerun's usage analytics are disabled on this machine (a per-user setting
    that the Rerun CLI writes; there is no environment variable for it)."""
    cfg = Path(os.environ.get("XDG_CONFIG_HOME", Path.home() / ".config")) / "rerun" \
        / "analytics.json"
    try:
        if json.loads(cfg.read_text()).get("analytics_enabled") is False:
            return
    except (OSError, ValueError):
        pass
    subprocess.run([sys.executable, "-m", "rerun", "analytics", "disable"],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
                   timeout=60)


class RerunLog:
    """One Rerun recording of a node's run (module docstring).

    Parameters
    ----------
    path : path or None
        The .rrd file to save to (None: no file).
    spawn : bool
        Also stream to a local viewer, started if needed.
    serve : bool
        Also serve a web viewer at http://<bind>:<web_port> (its gRPC proxy on
        ``grpc_port``); both bound to ``bind``, 127.0.0.1 unless told otherwise.
    """

    def __init__(self, application: str, gauge_names, gauge_x, span: float, path=None,
                 spawn: bool = False, serve: bool = False, bind: str = "127.0.0.1",
                 grpc_port: int = 9876, web_port: int = 9090, recording_id: str | None = None):
        analytics_off()
        import rerun as rr

        self.rr = rr
        self.rec = rr.RecordingStream(application, recording_id=recording_id)
        self.url = None
        self.viewer: subprocess.Popen | None = None
        sinks = [rr.FileSink(str(path))] if path is not None else []
        if spawn or serve:
            # the viewer from the CLI, so that its servers bind where we say (the SDK's own
            # server sinks bind 0.0.0.0 by default)
            cmd = [sys.executable, "-m", "rerun", "--bind", bind, "--port", str(grpc_port)]
            if serve:
                cmd += ["--serve-web", "--web-viewer-port", str(web_port)]
            # in a process group of its own: `python -m rerun` starts the native viewer as a
            # child, which outlives the wrapper unless the whole group is stopped
            self.viewer = subprocess.Popen(cmd, stdout=subprocess.DEVNULL,
                                           stderr=subprocess.DEVNULL, start_new_session=True)
            self.url = f"rerun+http://{bind}:{grpc_port}/proxy"
            sinks.append(rr.GrpcSink(self.url))
        if sinks:
            self.rec.set_sinks(*sinks)
        self.path = Path(path) if path is not None else None
        self.paths = [self.path] if path is not None else []
        self._raw: list = []  # raw strain blocks not sent yet
        self.names = list(gauge_names)
        self.span = float(span)
        self.gauge_x = np.asarray(gauge_x, float)
        self._static()

    def _static(self) -> None:
        """What every file holds from its start: the series' names, the gauges, the
        supports."""
        rr, r = self.rr, self.rec
        r.log("gauges/raw", rr.SeriesLines(names=self.names), static=True)
        r.log("gauges/filtered", rr.SeriesLines(names=self.names), static=True)
        r.log("span/gauges", rr.Points2D(np.column_stack([self.gauge_x,
                                                          np.zeros(len(self.gauge_x))]),
                                         labels=self.names, radii=0.15), static=True)
        r.log("span/supports", rr.Points2D([[0.0, 0.0], [self.span, 0.0]], radii=0.3,
                                           labels=["x = 0", "x = L"]), static=True)

    def rotate(self, path) -> None:
        """Finish this .rrd file and go on in ``path`` (the node's MCAP file rotated): what
        was logged so far stays in the old file, what comes next goes to the new one, which
        starts with the static entities again; a viewer, if any, goes on receiving. The
        files share one recording id, so a viewer opening several shows one run."""
        if self.path is None:
            return
        rr = self.rr
        self._send_raw()
        self.rec.flush()
        sinks = [rr.FileSink(str(path))]
        if self.url is not None:
            sinks.append(rr.GrpcSink(self.url))
        self.rec.set_sinks(*sinks)
        self.path = Path(path)
        self.paths.append(self.path)
        self._static()

    def strain(self, t_ns: np.ndarray, strain: np.ndarray) -> None:
        """A block of raw samples (n, n_gauges), plain strain (sent once ``RAW_BATCH_S``
        of them are in)."""
        t_ns = np.asarray(t_ns, "int64")
        if t_ns.size == 0:
            return
        self._raw.append((t_ns, np.asarray(strain, float)))
        if t_ns[-1] - self._raw[0][0][0] >= RAW_BATCH_S * 1e9:
            self._send_raw()

    def _send_raw(self) -> None:
        if not self._raw:
            return
        rr = self.rr
        t = np.concatenate([b[0] for b in self._raw])
        y = np.concatenate([b[1] for b in self._raw])
        self._raw = []
        self.rec.send_columns(
            "gauges/raw", indexes=[rr.TimeColumn("time", duration=t.astype("timedelta64[ns]"))],
            columns=rr.Scalars.columns(scalars=y * 1e6))

    def crossing(self, r, t_ns_of) -> None:
        """One :class:`~assess.estimation.online.CrossingResult`; ``t_ns_of`` maps the
        estimate's seconds to the data clock's integer ns."""
        self._send_raw()
        rr, rec, e = self.rr, self.rec, r.estimate
        t = np.array([t_ns_of(v) for v in e.times], "int64").astype("timedelta64[ns]")
        rec.send_columns("gauges/filtered", indexes=[rr.TimeColumn("time", duration=t)],
                         columns=rr.Scalars.columns(scalars=e.fitted_strain * 1e6))
        t_max = np.timedelta64(int(t_ns_of(e.time_of_max)), "ns")
        rec.set_time("time", duration=t_max)
        rec.set_time("crossing", sequence=r.crossing)
        x = e.sections
        rec.log("span/moment", rr.LineStrips2D([np.column_stack([x, e.moment_at_max / 1e3])],
                                               labels=[f"M(x) at the maximum, crossing "
                                                       f"{r.crossing}"]))
        rec.log("span/envelope", rr.LineStrips2D([np.column_stack([x, e.envelope / 1e3])],
                                                 labels=["envelope max_t M(x, t)"]))
        lo, hi = e.cop_interval
        rec.log("span/cop", rr.Points2D([[e.cop, e.max_total / 1e3]], radii=0.3,
                                        labels=[f"COP {e.cop:.2f} m [{lo:.2f}, {hi:.2f}]"]))
        # every vehicle of the event, each its own colour and label
        pts, labels, colours = [], [], []
        for j in range(e.event_vehicles):
            v = e.for_vehicle(j) if e.vehicles else e
            ax = v.axle_positions(np.array([e.time_of_max]))[0]
            on = (ax >= 0) & (ax <= self.span)
            pts += [[x, 0.0] for x in ax[on]]
            labels += [f"vehicle {j + 1} {v.lane} {v.speed * 3.6:.0f} km/h "
                       f"{v.gross_weight / 1e3:.0f} kN"] * int(on.sum())
            colours += [_VEHICLE_COLOURS[j % len(_VEHICLE_COLOURS)]] * int(on.sum())
        rec.log("span/axles", rr.Points2D(np.reshape(pts, (-1, 2)), radii=0.2,
                                          labels=labels, colors=colours))
        for name, v in (("daf", e.daf), ("fdaf", e.fdaf),
                        ("safety_coefficient", e.safety_coefficient),
                        ("gross_weight_kN", e.gross_weight / 1e3)):
            rec.log(f"crossing/{name}", rr.Scalars(v))
        self._quality(r)
        rec.reset_time()

    def _quality(self, r) -> None:
        """The crossing's quality (at its time, set by :meth:`crossing`): the text entry, each
        gauge used or set aside, the residual health."""
        rr, rec, q = self.rr, self.rec, r.quality
        # a quality that names no gauge used: every gauge it did not set aside was used
        used = [(n in q.gauges_used) if q.gauges_used else (n not in q.excluded)
                for n in self.names]
        h = float(q.residual_health)
        text = (f"crossing {r.crossing}: {q.summary()}; {sum(used)} of {len(used)} gauges "
                f"used" + (f", residual {h:.2f} x noise" if np.isfinite(h) else ""))
        rec.log("quality/text", rr.TextLog(text, level=rr.TextLogLevel.WARN if q.flagged
                                           else rr.TextLogLevel.INFO))
        for n, u in zip(self.names, used, strict=True):
            rec.log(f"quality/gauges/{n}", rr.Scalars(1.0 if u else 0.0))
        if np.isfinite(h):
            rec.log("quality/residual_health", rr.Scalars(h))
        colours = [(40, 180, 60) if u else (220, 40, 40) for u in used]
        labels = [n if u else f"{n} {q.excluded.get(n, 'not used')}"
                  for n, u in zip(self.names, used, strict=True)]
        rec.log("span/gauge_state", rr.Points2D(
            np.column_stack([self.gauge_x, np.zeros(len(self.gauge_x))]), colors=colours,
            labels=labels, radii=0.2))

    def event(self, t_ns: int | None, text: str, level: str = "WARN") -> None:
        rr = self.rr
        if t_ns is not None:
            self.rec.set_time("time", duration=np.timedelta64(int(t_ns), "ns"))
        self.rec.log("events", rr.TextLog(text, level=getattr(rr.TextLogLevel, level)))
        self.rec.reset_time()

    def close(self, stop_viewer: bool = False) -> None:
        """Flush and close the recording; the viewer, if any, keeps running unless
        ``stop_viewer`` (then its whole process group is stopped: the ``python -m rerun``
        wrapper and the native viewer it started)."""
        self._send_raw()
        self.rec.flush()
        self.rec.disconnect()
        if stop_viewer and self.viewer is not None:
            stop_group(self.viewer)

    @property
    def viewer_running(self) -> bool:
        """Whether a process of the viewer's group is still running."""
        return self.viewer is not None and bool(group_processes(self.viewer.pid))


def group_processes(pgid: int) -> list[int]:
    """The live (not zombie) processes of a process group, from /proc."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue  # gone meanwhile
        if int(fields[2]) == pgid and fields[0] != "Z":  # state, ppid, pgrp, ...
            out.append(int(d.name))
    return out


def stop_group(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """Stop a process started with ``start_new_session`` and every process of its group:
    SIGTERM, then SIGKILL what is left after ``timeout_s``; the leader is reaped."""
    pgid = proc.pid
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            break
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            proc.poll()  # the leader, reaped here (a zombie until then)
            if not group_processes(pgid):
                break
            time.sleep(0.05)
        else:
            continue
        break
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
