"""Where independent tasks run: in this process, or on a Dask ``distributed`` cluster.

A :class:`Pool` hands out ``fn(*args)`` for a list of argument tuples and yields each result as it
finishes. On a cluster, a task whose worker dies is rescheduled by the Dask scheduler on another
worker (up to ``distributed.scheduler.allowed-failures`` times); the pool reads the scheduler's
``remove-worker`` events afterwards to say which of its tasks that happened to
(:meth:`Pool.losses`).

:func:`open_pool` gives the pool a command asks for: serial with ``jobs=1`` and no scheduler, an
in-process ``LocalCluster`` of ``jobs`` single-threaded worker processes, or the existing cluster
at ``scheduler`` (``tcp://HOST:PORT``).
"""

from __future__ import annotations

import logging
import os
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence


class ClusterError(RuntimeError):
    """The cluster could not be reached, or could not finish a task."""


@dataclass(frozen=True)
class Losses:
    """Workers that died while running a pool's tasks, and the tasks they were running (which the
    scheduler then ran again elsewhere)."""

    workers: int
    tasks: int

    def __str__(self) -> str:
        return f"{self.workers} worker(s) died; the {self.tasks} task(s) assigned to them were run again on other workers"


class Pool:
    """Runs tasks in this process (``client`` None) or on the cluster of a ``distributed.Client``."""

    def __init__(self, client=None):
        self.client = client
        self._prefix = f"designer-{uuid.uuid4().hex[:12]}"
        self._count = 0

    @property
    def workers(self) -> int:
        """Worker threads available (1 in this process)."""
        if self.client is None:
            return 1
        return max(1, sum(self.client.nthreads().values()))

    def imap(self, fn: Callable, tasks: Sequence[tuple], *, window: int | None = None) -> Iterator[tuple[int, Any, str | None]]:
        """Run ``fn(*tasks[i])`` for every ``i``; yield ``(i, result, None)`` as each finishes.

        In this process the order is ``i``'s; on a cluster it is the order of completion, with at
        most ``window`` tasks (default: twice the worker threads) submitted and not yet collected,
        so a long campaign never holds all its tasks or results at once. A task the cluster could
        not finish (its workers kept dying) gives ``(i, None, reason)``. An exception raised by
        ``fn`` itself is raised here.
        """
        if self.client is None:
            for i, args in enumerate(tasks):
                yield i, fn(*args), None
            return
        from distributed import as_completed
        from distributed import KilledWorker

        window = window or 2 * self.workers
        pending = as_completed()
        index = {}
        submitted = 0

        def submit():
            nonlocal submitted
            key = f"{self._prefix}-{self._count}"
            self._count += 1
            future = self.client.submit(fn, *tasks[submitted], key=key, pure=False)
            index[future.key] = submitted
            pending.add(future)
            submitted += 1

        while submitted < min(window, len(tasks)):
            submit()
        for future in pending:
            i = index.pop(future.key)
            try:
                yield i, future.result(), None
            except KilledWorker as exc:
                yield i, None, f"the cluster gave up on it: {exc}"
            finally:
                future.release()
            if submitted < len(tasks):
                submit()

    def losses(self) -> Losses:
        """Workers that died while running this pool's tasks so far (none in this process)."""
        if self.client is None:
            return Losses(0, 0)
        workers, tasks = set(), set()
        for _, event in self.client.get_events("all"):
            if isinstance(event, dict) and event.get("action") == "remove-worker" and not event.get("expected"):
                mine = {k for k in event.get("processing-tasks", ()) if str(k).startswith(self._prefix)}
                if mine:
                    workers.add(event.get("worker"))
                    tasks |= mine
        return Losses(len(workers), len(tasks))


#: Memory of a worker process before its first task (Python, NumPy, SciPy, distributed), bytes:
#: about 150 MiB measured, rounded up.
WORKER_BASE = 256 * 2**20


def available_memory() -> float | None:
    """Bytes of memory the machine can still give (``MemAvailable`` of /proc/meminfo), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def capped_jobs(jobs: int, task_bytes: float = 0.0) -> tuple[int, str | None]:
    """The worker processes a local cluster may start for ``jobs``: at most one per core and as
    many as the available memory holds at :data:`WORKER_BASE` plus ``task_bytes`` each; with the
    line saying why when fewer than asked."""
    cores = os.cpu_count() or 1
    free, each = available_memory(), WORKER_BASE + max(0.0, task_bytes)
    most = max(1, min(cores, int(free // each) if free else cores))
    if jobs <= most:
        return jobs, None
    held = f", {free / 2**30:.1f} GiB available at about {each / 2**30:.2f} GiB a worker" if free else ""
    return most, f"warning: --jobs {jobs}: this machine holds {most} worker process(es) ({cores} cores{held}); running {most}"


@contextmanager
def open_pool(jobs: int | None = None, scheduler: str | None = None, *, timeout: float = 10.0,
              task_bytes: float = 0.0) -> Iterator[Pool]:
    """The pool a command runs on, shut down (a local cluster) or disconnected (a remote one) at the end.

    jobs : worker processes of a local cluster (default: one per core); 1 without ``scheduler``
        runs everything in this process
    scheduler : address of an existing Dask scheduler, e.g. ``tcp://10.0.0.5:8786``; ``jobs`` is
        then ignored (the cluster has the workers it has)
    timeout : s, to connect to ``scheduler``, and again for a first worker to be there
    task_bytes : memory one task needs, bytes: a local cluster starts no more workers than
        :func:`capped_jobs` allows (and says so)
    """
    jobs, why = capped_jobs(jobs or os.cpu_count() or 1, task_bytes)
    if why and scheduler is None:
        logging.getLogger("designer.cluster").warning(why)
    if scheduler is None and jobs == 1:
        yield Pool(None)
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        probe(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"--scheduler {scheduler}: cannot connect ({exc.__class__.__name__}: {exc})") from None
        except Exception as exc:  # noqa: BLE001 — whatever answered is not a Dask scheduler designer can use
            raise ClusterError(f"--scheduler {scheduler}: not a Dask scheduler designer can use "
                               f"({exc.__class__.__name__}: {str(exc)[:100]})") from None
        with client:
            _wait_for_workers(client, scheduler, timeout)
            yield Pool(client)
        return
    # One single-threaded process per worker: the simulation is numpy-bound and holds the GIL.
    # No dashboard; the scheduler's small HTTP server (health checks) on any free port, not 8787.
    with LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": ":0"}, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield Pool(client)


#: The schemes of a scheduler address designer connects to (distributed's TCP, TLS and websockets).
SCHEMES = ("tcp", "tls", "ws", "wss")
#: Most bytes a Dask handshake announces (its first frame: a few hundred bytes of versions).
MAX_HANDSHAKE = 1_000_000


def parse_address(scheduler: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler address ``SCHEME://HOST:PORT`` (``HOST:PORT`` is TCP).

    Raises
    ------
    ClusterError
        Naming the address and what is wrong with it.
    """
    from urllib.parse import urlsplit

    text = str(scheduler).strip()
    where = f"--scheduler {text[:100]!r}"
    try:
        parts = urlsplit(text if "://" in text else f"tcp://{text}")
        port = parts.port
    except ValueError as exc:
        raise ClusterError(f"{where}: not an address tcp://HOST:PORT ({exc})") from None
    if parts.scheme not in SCHEMES:
        raise ClusterError(f"{where}: the scheme must be one of {', '.join(SCHEMES)}, got {parts.scheme!r}")
    if not parts.hostname or port is None or port == 0 or parts.path not in ("", "/") or parts.query:
        raise ClusterError(f"{where}: not an address {parts.scheme}://HOST:PORT (a host and a port 1–65535)")
    return parts.scheme, parts.hostname, port


def probe(scheduler: str | None, timeout: float) -> None:
    """With a ``scheduler`` (None: nothing to check), check that a Dask scheduler answers at ``scheduler`` before any work: its address is valid
    and, over TCP, what answers sends a Dask handshake (its first 8 bytes the length of a small
    frame, packed as distributed packs it, ``struct.pack("Q", …)``) within ``timeout`` s. Another service is named as such, not read as a
    message of gigabytes.

    Raises
    ------
    ClusterError
        Naming the scheduler and what answered.
    """
    import socket
    import struct

    if scheduler is None:
        return
    scheme, host, port = parse_address(scheduler)
    if scheme != "tcp":
        return  # TLS and websockets speak their own handshake first; distributed checks them
    try:
        with socket.create_connection((host, port), timeout=timeout) as conn:
            head = b""
            while len(head) < 8:
                chunk = conn.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except socket.timeout:
        raise ClusterError(f"--scheduler {scheduler}: no Dask handshake within {timeout:g} s: "
                           "what answers there is not a Dask scheduler") from None
    except OSError as exc:
        raise ClusterError(f"--scheduler {scheduler}: cannot connect ({exc.__class__.__name__}: {exc})") from None
    if len(head) < 8 or not 0 < struct.unpack("Q", head)[0] <= MAX_HANDSHAKE:
        raise ClusterError(f"--scheduler {scheduler}: what answers is not a Dask scheduler "
                           f"(its first bytes {head[:8]!r} are not a Dask handshake)")


def _wait_for_workers(client, scheduler: str, timeout: float) -> None:
    start = time.monotonic()
    while not client.nthreads():
        if time.monotonic() - start > timeout:
            raise ClusterError(f"--scheduler {scheduler}: no worker joined within {timeout:g} s "
                               f"(start some with `dask worker {scheduler}`)")
        time.sleep(0.2)
