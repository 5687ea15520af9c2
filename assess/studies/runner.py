"""Map independent tasks on a local process pool or a Dask cluster, with resume.

A campaign is a list of tasks, each a picklable, frozen description that a pure function
turns into rows (one per crossing). Every task carries its own random seed (derived with
``numpy.random.SeedSequence.spawn`` when the task list is built), so the rows do not depend
on where, in which order or by how many workers the tasks run.

With a checkpoint folder every finished task is written there at once (an atomic rename),
and a campaign started again with the same folder runs only the tasks that are missing; a
manifest of the task list makes sure a folder is never resumed with different tasks.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
import pickle
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from assess.errors import ConfigError

__all__ = ["parse_row", "run_tasks"]

log = logging.getLogger(__name__)

Row = dict


def _digest(tasks: Sequence) -> str:
    h = hashlib.sha256()
    for t in tasks:
        h.update(pickle.dumps(t, protocol=4))
    return h.hexdigest()


class _Checkpoint:
    def __init__(self, folder: Path, tasks: Sequence):
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        manifest = folder / "campaign.json"
        digest = _digest(tasks)
        if manifest.exists():
            old = json.loads(manifest.read_text())
            if old.get("digest") != digest:
                raise ConfigError(
                    f"checkpoint folder {folder} holds a different campaign "
                    f"({old.get('tasks')} tasks); use a new --out folder or delete it"
                )
        else:
            manifest.write_text(json.dumps({"digest": digest, "tasks": len(tasks)}))

    def path(self, i: int) -> Path:
        return self.folder / f"task_{i:06d}.csv"

    def load(self, i: int) -> list[Row] | None:
        p = self.path(i)
        if not p.exists():
            return None
        with p.open(newline="") as fh:
            return [parse_row(r) for r in csv.DictReader(fh)]

    def save(self, i: int, rows: list[Row]) -> None:
        p = self.path(i)
        tmp = p.with_suffix(".tmp")
        with tmp.open("w", newline="") as fh:
            if rows:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
        os.replace(tmp, p)


def parse_row(r: dict) -> Row:
    """A CSV row back to numbers where it holds numbers (ints stay ints)."""
    out = {}
    for k, v in r.items():
        try:
            f = float(v)
            out[k] = int(f) if v.lstrip("-").isdigit() else f
        except ValueError:
            out[k] = v
    return out


def run_tasks(
    fn: Callable[[object], list[Row]],
    tasks: Sequence,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    checkpoint: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
    weight: Callable[[object], int] = lambda t: 1,
    pool=None,
) -> list[list[Row]]:
    """Run ``fn`` on every task; return the rows of each task in task order.

    Parameters
    ----------
    fn
        A module-level function (workers import it) mapping a task to its rows.
    tasks
        Picklable task descriptions.
    workers
        Local processes; default all cores; 1 runs in this process.
    scheduler
        Address of a Dask distributed scheduler (``tcp://127.0.0.1:8786``); overrides
        ``workers``.
    checkpoint
        Folder to write finished tasks to and to resume from.
    progress
        Called with ``weight(task)`` as each task finishes (also for resumed ones).
    pool
        An open ``concurrent.futures`` executor to run on instead of a new local pool (so
        that workers keep what they cached between calls); ``workers`` is then ignored.
    """
    tasks = list(tasks)
    results: list[list[Row] | None] = [None] * len(tasks)
    ck = _Checkpoint(Path(checkpoint), tasks) if checkpoint is not None else None
    todo = []
    for i, t in enumerate(tasks):
        rows = ck.load(i) if ck else None
        if rows is not None:
            results[i] = rows
            if progress:
                progress(weight(t))
        else:
            todo.append(i)
    if ck and len(todo) < len(tasks):
        log.info("resuming: %d of %d tasks already done", len(tasks) - len(todo), len(tasks))

    def done(i, rows):
        results[i] = rows
        if ck:
            ck.save(i, rows)
        if progress:
            progress(weight(tasks[i]))

    if scheduler is not None:
        _run_dask(fn, tasks, todo, scheduler, done)
    elif pool is not None and todo:
        pending = {pool.submit(fn, tasks[i]): i for i in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                done(pending.pop(f), f.result())
    elif (workers or os.cpu_count() or 1) <= 1 or len(todo) <= 1:
        for i in todo:
            done(i, fn(tasks[i]))
    else:
        n = min(workers or os.cpu_count() or 1, len(todo))
        with LocalPool(n) as pool:
            pending = {pool.submit(fn, tasks[i]): i for i in todo}
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    done(pending.pop(f), f.result())
    return [r if r is not None else [] for r in results]


# how often a pool worker looks whether its parent is still there, s
PARENT_CHECK_S = 0.5


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_CHECK_S)
        if os.getppid() != parent:  # re-parented: the process that started us has died
            os._exit(1)


def _worker_init() -> None:
    """Pool workers leave Ctrl-C to the main process (a terminal sends it to them all): the
    main process stops them, and no worker prints a traceback of its own; the SIGTERM it
    stops them with ends them outright (a forked worker would otherwise inherit the
    command's handler, which turns SIGTERM into KeyboardInterrupt). And a worker ends
    with its parent: a parent killed outright (SIGKILL, the OOM killer) runs no clean-up,
    and its workers would otherwise compute on, orphaned; a thread in each one sees it
    re-parented and ends it. A worker runs crossing after crossing, so it keeps their freed
    memory for the next (:mod:`assess.model.memory`)."""
    import signal
    import threading

    from assess.model.memory import retain_freed_memory

    retain_freed_memory()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True,
                     name="parent-watch").start()


class LocalPool(ProcessPoolExecutor):
    """A local process pool that stops at once when its ``with`` block is left by an
    exception.

    Leaving the block normally waits for the tasks, as ``ProcessPoolExecutor`` does. Leaving
    it by an exception (Ctrl-C, SIGTERM turned into KeyboardInterrupt, a failed task) cancels
    the queued tasks and ends the workers, busy or idle, before the exception goes on: the
    plain executor would wait for the queued tasks, and the interpreter's exit handler for
    the idle workers. Finished tasks are already checkpointed; the interrupted ones run again
    on resume.

    Parameters
    ----------
    workers : int
        Worker processes.
    """

    def __init__(self, workers: int):
        super().__init__(max_workers=workers, initializer=_worker_init)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.shutdown(wait=True)
            return False
        import signal
        import threading

        # a second Ctrl-C must not break off the stop half-way and leave workers behind
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self.stop_now()
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
        return False

    def stop_now(self) -> None:
        """Cancel the queued tasks and end the workers; return once they are gone."""
        procs = list((self._processes or {}).values())
        for p in procs:
            p.terminate()
        self.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.join(5.0)
            if p.is_alive():  # SIGTERM not obeyed within 5 s
                p.kill()
                p.join()


def _run_dask(fn, tasks, todo, address, done) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - a dependency of the package
        raise ConfigError("--scheduler needs the 'distributed' package") from None
    try:
        client = Client(address, timeout="10s")
    except OSError as exc:
        raise ConfigError(f"scheduler = {address!r}: cannot connect ({exc})") from None
    try:
        futures = {client.submit(fn, tasks[i], pure=False): i for i in todo}
        for fut in as_completed(list(futures)):
            done(futures[fut], fut.result())
    finally:
        client.close()
