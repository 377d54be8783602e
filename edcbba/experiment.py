"""From a scenario to a batch of runs, and running them on one of three back ends.

The batch is the Cartesian product of the sweep with the replicates, in a fixed order;
every run is independent and seeded from (scenario seed, replicate), so its numbers do
not depend on where it ran, how many workers there were or in which order runs finished.

Back ends, behind one interface (:class:`Executor`): in this process (for debugging and
tests), local worker processes (one per core by default), and a Dask distributed cluster
(a scheduler address, or ``local`` to start a ``LocalCluster``). Runs travel in chunks,
so scheduling costs little next to the runs themselves.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import threading
import traceback
import urllib.parse
import warnings
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from edcbba.outcome import Outcome
from edcbba.run import RunResult, RunSpec, failed_result, run_one, simulate
from edcbba.scenario import Scenario


def expand(scenario: Scenario) -> list[RunSpec]:
    """Every run of the scenario: sweep points in order, replicates innermost."""
    specs = []
    for swept, resolved in scenario.run_settings():
        for replicate in range(scenario.replicates):
            specs.append(RunSpec(resolved, replicate, tuple(swept.items()), index=len(specs)))
    return specs


def same_world_runs(scenario: Scenario, point: int, replicate: int) -> dict[str, Outcome]:
    """Every swept protocol simulated on one world: one sweep point, one replicate.

    The world (agents, tasks, channel draws) depends on the replicate only, so each
    protocol meets the same instance. Where the scenario does not sweep the protocol,
    the one protocol it names is run.

    Args:
        scenario: the scenario as loaded (with its sweep).
        point: index of the sweep point in :meth:`Scenario.run_settings` order.
        replicate: replicate index.

    Returns:
        Protocol name -> its simulation's `Outcome`, in the order the sweep lists the
        protocols.

    Raises:
        IndexError: if ``point`` or ``replicate`` is out of range.
        ScenarioError: a swept key that does not exist or a value it cannot take.
    """
    points = scenario.run_settings()
    if not 0 <= point < len(points):
        raise IndexError(f"sweep point {point}: allowed 0..{len(points) - 1}")
    if not 0 <= replicate < scenario.replicates:
        raise IndexError(f"replicate {replicate}: allowed 0..{scenario.replicates - 1}")
    _, resolved = points[point]
    protocols = scenario.sweep.get("algorithm.protocol", [resolved.algorithm.protocol])
    outcomes = {}
    for protocol in protocols:
        variant = resolved.model_copy(
            update={"algorithm": resolved.algorithm.model_copy(update={"protocol": protocol})}
        )
        outcomes[protocol] = simulate(RunSpec(variant, replicate))
    return outcomes


def run_chunk(specs: Sequence[RunSpec], trace: bool = False) -> list[RunResult]:
    """Run each spec (traced if asked); a run that raises is returned as a failed result."""
    results = []
    for spec in specs:
        try:
            # Untraced, the call is run_one(spec) as before (tests replace run_one).
            results.append(run_one(spec, trace=True) if trace else run_one(spec))
        except Exception as exc:  # noqa: BLE001 - recorded with the run, the batch goes on
            error = f"{type(exc).__name__}: {exc}"
            results.append(failed_result(spec, error, traceback.format_exc()))
    return results


def chunked(specs: Sequence[RunSpec], workers: int, max_chunk: int = 16) -> list[list[RunSpec]]:
    """Chunks small enough to balance the load and to lose little if a worker dies."""
    size = max(1, min(max_chunk, len(specs) // max(1, workers * 8)))
    return [list(specs[i : i + size]) for i in range(0, len(specs), size)]


class Executor(Protocol):
    """Runs chunks of specs somewhere and yields each chunk's results as it completes."""

    workers: int

    def run(
        self, chunks: Sequence[list[RunSpec]], trace: bool = False
    ) -> Iterator[list[RunResult]]:
        """Yield the results of every chunk, in completion order (runs traced if asked)."""
        ...

    def close(self) -> None:
        """Release workers and connections."""
        ...


class InProcessExecutor:
    """Runs every chunk here, one after the other."""

    workers = 1

    def run(  # noqa: D102
        self, chunks: Sequence[list[RunSpec]], trace: bool = False
    ) -> Iterator[list[RunResult]]:
        for chunk in chunks:
            yield run_chunk(chunk, trace)

    def close(self) -> None:  # noqa: D102
        pass


def _worker_signals() -> None:
    """In a worker: Ctrl-C is the main process's to handle; SIGTERM and SIGHUP just end it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def _stop(pool: ProcessPoolExecutor, grace_s: float = 2.0) -> None:
    """Stop a pool now: cancel what waits, terminate the workers (kill those that linger)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.terminate()
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            process.join(grace_s)
            if process.is_alive():
                process.kill()
                process.join(grace_s)


class ProcessExecutor:
    """Local worker processes.

    A worker that dies takes only its chunk in flight with it: the pool is restarted
    once and the unfinished chunks go on. Workers ignore Ctrl-C; when the batch stops
    early (interrupted, or its consumer gave up) they are terminated, not waited for.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def run(  # noqa: D102
        self, chunks: Sequence[list[RunSpec]], trace: bool = False
    ) -> Iterator[list[RunResult]]:
        remaining = list(chunks)
        restarts = 0
        while remaining:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_signals)
            futures = {
                self._pool.submit(run_chunk, chunk, trace): n for n, chunk in enumerate(remaining)
            }
            done_ids: set[int] = set()
            finished_all = False
            try:
                pending = set(futures)
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in finished:
                        results = future.result()
                        done_ids.add(futures[future])
                        yield results
                remaining = []
                finished_all = True
            except BrokenProcessPool:
                restarts += 1
                if restarts > 1:
                    raise
                remaining = [c for n, c in enumerate(remaining) if n not in done_ids]
            finally:
                if finished_all:
                    self._pool.shutdown(wait=True)
                else:
                    _stop(self._pool)

    def close(self) -> None:  # noqa: D102
        if self._pool is not None:
            _stop(self._pool)


def quiet_dask() -> None:
    """Silence Dask's loggers and warnings: a stopped cluster says nothing."""
    for name in ("distributed", "dask", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    warnings.filterwarnings("ignore", module=r"(distributed|dask|tornado)(\..*)?")


class DaskExecutor:
    """A Dask distributed cluster: ``scheduler`` is ``tcp://HOST:PORT`` or ``local``."""

    def __init__(self, scheduler: str, workers: int) -> None:
        from dask.distributed import Client, LocalCluster

        self._cluster = None
        self._client = None
        if scheduler == "local":
            # The cluster's processes inherit an ignored Ctrl-C: the main process stops them.
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
            try:
                with warnings.catch_warnings():
                    # Its HTTP server takes another port when 8787 is taken (another
                    # cluster on the machine): nothing to report.
                    warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")
                    self._cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        # A worker that outlives the scheduler at Ctrl-C logs heartbeat
                        # failures at ERROR; a run's own failure is stored with the run.
                        silence_logs=logging.CRITICAL,
                    )
            finally:
                if previous is not None:
                    signal.signal(signal.SIGINT, previous)
            self._client = Client(self._cluster)
        else:
            self._client = Client(scheduler, timeout="3s")
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})) or workers)

    def run(  # noqa: D102
        self, chunks: Sequence[list[RunSpec]], trace: bool = False
    ) -> Iterator[list[RunResult]]:
        from dask.distributed import as_completed

        futures = [self._client.submit(run_chunk, chunk, trace, pure=False) for chunk in chunks]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            with contextlib.suppress(Exception):
                self._client.cancel(futures)

    def close(self) -> None:  # noqa: D102
        quiet_dask()
        with contextlib.suppress(Exception):
            if self._client is not None:
                self._client.close(timeout=5)
        with contextlib.suppress(Exception):
            if self._cluster is not None:
                self._cluster.close(timeout=5)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


#: Address schemes of a Dask scheduler reachable over TCP, and Dask's default port.
SCHEDULER_SCHEMES = ("tcp", "tls")
DEFAULT_SCHEDULER_PORT = 8786


def scheduler_endpoint(address: str) -> tuple[str, int]:
    """The host and port of a scheduler address ``tcp://HOST[:PORT]``.

    Raises:
        ValueError: saying what is wrong with the address.
    """
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in SCHEDULER_SCHEMES:
        raise ValueError("give tcp://HOST:PORT (or tls://HOST:PORT), or 'local'")
    parts = urllib.parse.urlsplit(f"//{rest}")
    try:
        port = parts.port
    except ValueError:
        port = -1
    if port is not None and not 0 < port < 65536:
        raise ValueError(f"port {rest.rpartition(':')[2]!r} is not a port number (1-65535)")
    if not parts.hostname or parts.path not in ("", "/") or parts.query or parts.fragment:
        raise ValueError("give tcp://HOST:PORT (or tls://HOST:PORT), or 'local'")
    return parts.hostname, port or DEFAULT_SCHEDULER_PORT


def _resolve(host: str, port: int, timeout_s: float) -> list[Any]:
    """``getaddrinfo`` with a time limit (in a thread left behind if the resolver hangs)."""
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box["found"] = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except OSError as exc:
            box["error"] = exc

    thread = threading.Thread(target=work, daemon=True)
    thread.start()
    thread.join(timeout_s)
    if "error" in box:
        raise OSError(f"cannot resolve host {host!r} ({box['error']})")
    if "found" not in box:
        raise OSError(f"cannot resolve host {host!r} within {timeout_s:g} s")
    return box["found"]


def probe_scheduler(address: str, timeout_s: float = 2.5) -> None:
    """Check that something listens at a scheduler address, within ``timeout_s``.

    Raises:
        ValueError: the address is not one (unknown scheme, no host, bad port).
        OSError: the host does not resolve or nothing answers there in time.
    """
    host, port = scheduler_endpoint(address)
    errors = []
    for family, kind, proto, _, sockaddr in _resolve(host, port, timeout_s):
        with socket.socket(family, kind, proto) as sock:
            sock.settimeout(timeout_s)
            try:
                sock.connect(sockaddr)
                return
            except TimeoutError:
                errors.append(f"no answer within {timeout_s:g} s")
            except OSError as exc:
                errors.append(exc.strerror or str(exc))
    raise OSError(f"nothing answers at {host}:{port} ({'; '.join(dict.fromkeys(errors))})")


def make_executor(workers: int, scheduler: str | None = None) -> Executor:
    """The back end for ``--workers`` and ``--scheduler``."""
    if scheduler:
        return DaskExecutor(scheduler, workers)
    if workers <= 1:
        return InProcessExecutor()
    return ProcessExecutor(workers)


def default_workers() -> int:
    """One worker per core."""
    return os.cpu_count() or 1
