"""Run independent cells (sweep points, battery runs) on local processes or on a Dask cluster.

One interface, :func:`run_cells`, for every backend:

* ``local`` (default): ``jobs`` worker processes of this machine (``concurrent.futures``); ``jobs=1`` runs in this
  process. A worker that dies (``BrokenProcessPool``) is replaced and the cells that were not finished are
  submitted again, up to ``retries`` times each.
* ``dask``: a Dask ``distributed`` scheduler at ``address`` (``tcp://host:8786``), or, without an address, a
  ``LocalCluster`` of ``jobs`` single-threaded worker processes on loopback. The scheduler reruns the tasks of a
  worker that dies (``distributed.scheduler.allowed-failures`` times, set from ``retries`` for a cluster started
  here, whose workers also run without Dask's profiler); a task that still fails reports ``KilledWorker``. Needs
  the ``[cluster]`` extra.

A cell is ``fn(item)`` with a module-level ``fn``: its result must not depend on where it runs. A cell that raises
is an error outcome (``"TypeError: ..."`` with the last traceback lines), never an exception of the sweep. With a
:class:`~momentum_wbc.sim.cellstream.CellStream`, each outcome is written to disk as it arrives, and cells already
in the stream (a resumed run) are not run again. docs/cluster.md compares the engines.
"""

from __future__ import annotations

import logging
import traceback
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from ..exceptions import InputError
from .cellstream import CellStream

LOGGER = logging.getLogger(__name__)

BACKENDS = ("local", "dask")
CLUSTER_EXTRA = "momentum-wbc[cluster]"


class MissingExtra(InputError):
    """An optional dependency of the chosen backend is not installed."""


@dataclass
class ExecutorConfig:
    """Where the cells run.

    Attributes:
        backend: ``"local"`` (processes of this machine) or ``"dask"`` (a Dask distributed cluster).
        jobs: local worker processes; for ``dask`` without ``address``: the workers of the local cluster.
        address: the Dask scheduler (``tcp://host:port``); None starts a ``LocalCluster`` on loopback.
        retries: times a cell is run again after its worker died (not after it raised: a cell is deterministic).
        dask_profiler: for a local Dask cluster: keep Dask's statistical profiler on in the workers (it samples the
            running cell every 10 ms: 20-25 % of a cell's time here, docs/cluster.md; off by default).
    """

    backend: str = "local"
    jobs: int = 2
    address: str | None = None
    retries: int = 3
    dask_profiler: bool = False

    def validate(self) -> None:
        """Raise :class:`InputError` on an unknown backend, ``jobs < 1``, ``retries < 0`` or a stray address."""
        if self.backend not in BACKENDS:
            raise InputError(f"backend={self.backend!r} but must be one of {BACKENDS}")
        if self.jobs < 1:
            raise InputError(f"jobs={self.jobs} must be >= 1")
        if self.retries < 0:
            raise InputError(f"retries={self.retries} must be >= 0")
        if self.address is not None and self.backend == "local":
            raise InputError("--address needs --backend dask")


@dataclass
class CellOutcome:
    """What became of one cell.

    Attributes:
        key: the cell's key (unique in the run).
        value: ``fn(item)``, or None after an error.
        error: None, or the error text (exception type, message and the last traceback lines).
        resumed: the value was read from the stream of an earlier run, not computed now.
    """

    key: str
    value: Any = None
    error: str | None = None
    resumed: bool = False

    @property
    def ok(self) -> bool:
        """The cell finished without an error."""
        return self.error is None


def guarded_call(fn: Callable, item: Any) -> tuple[bool, Any]:
    """``(True, fn(item))``, or ``(False, error text)`` if it raises: runs on the worker."""
    try:
        return True, fn(item)
    except Exception as err:  # noqa: BLE001 - a cell that raises is an outcome, the sweep goes on
        tb = traceback.format_exception(type(err), err, err.__traceback__)
        return False, f"{type(err).__name__}: {err}\n" + "".join(tb[-3:]).rstrip()


# ---------------------------------------------------------------------------------------------- backends
# A backend's run(fn, todo) yields (index, ok, payload) as cells finish; todo is [(index, item)].


class _InProcess:
    def run(self, fn: Callable, todo: Sequence[tuple[int, Any]]) -> Iterator[tuple[int, bool, Any]]:
        for k, item in todo:
            yield (k, *guarded_call(fn, item))

    def close(self) -> None:
        """Nothing to release."""


class _LocalProcesses:
    """A process pool, replaced when a worker dies; unfinished cells are submitted again."""

    def __init__(self, jobs: int, retries: int):
        self.jobs, self.retries = jobs, retries

    def run(self, fn: Callable, todo: Sequence[tuple[int, Any]]) -> Iterator[tuple[int, bool, Any]]:
        pending = dict(todo)
        deaths: dict[int, int] = dict.fromkeys(pending, 0)
        while pending:
            pool = ProcessPoolExecutor(max_workers=min(self.jobs, len(pending)))
            futures = {pool.submit(guarded_call, fn, item): k for k, item in pending.items()}
            broken = False
            try:
                for fut in as_completed(futures):
                    k = futures[fut]
                    try:
                        ok, payload = fut.result()
                    except BrokenProcessPool:
                        # which cell's worker died is unknown: every unfinished cell is charged one attempt
                        broken = True
                        deaths[k] += 1
                        if deaths[k] > self.retries:
                            del pending[k]
                            yield k, False, f"WorkerDied: its worker process died {deaths[k]} times"
                        continue
                    del pending[k]
                    yield k, ok, payload
            finally:
                pool.shutdown(wait=not broken, cancel_futures=True)
            if broken and pending:
                LOGGER.warning("a worker process died: %d unfinished cells submitted again", len(pending))

    def close(self) -> None:
        """The pools are closed by run()."""


def _import_distributed():
    try:
        import distributed
    except ImportError as err:
        raise MissingExtra(f"--backend dask needs Dask distributed: pip install '{CLUSTER_EXTRA}'") from err
    return distributed


class _Dask:
    """Tasks on a Dask distributed cluster (an existing scheduler, or a LocalCluster started here)."""

    def __init__(self, jobs: int, address: str | None, retries: int, profiler: bool = False):
        distributed = _import_distributed()
        import dask

        self._distributed = distributed
        self._cluster = None
        if address is None:
            local = {"distributed.scheduler.allowed-failures": retries, "distributed.worker.profile.enabled": profiler}
            with dask.config.set(local):
                self._cluster = distributed.LocalCluster(
                    n_workers=jobs, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
                )
                self.client = distributed.Client(self._cluster)
        else:
            self.client = distributed.Client(address)
        LOGGER.info(
            "dask: %d workers at %s", len(self.client.scheduler_info()["workers"]), self.client.scheduler.address
        )

    def run(self, fn: Callable, todo: Sequence[tuple[int, Any]]) -> Iterator[tuple[int, bool, Any]]:
        prefix = f"cell-{uuid.uuid4().hex[:8]}"
        futures = {self.client.submit(guarded_call, fn, item, key=f"{prefix}-{k}", pure=False): k for k, item in todo}
        try:
            for fut in self._distributed.as_completed(futures):
                k = futures[fut]
                try:
                    ok, payload = fut.result()
                except Exception as err:  # noqa: BLE001 - KilledWorker, a lost scheduler: this cell's outcome
                    ok, payload = False, f"{type(err).__name__}: {err}"
                fut.release()
                yield k, ok, payload
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        """Close the client and, if it was started here, the local cluster."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_backend(config: ExecutorConfig):
    """The backend object of ``config`` (``run(fn, todo)`` and ``close()``).

    Raises:
        MissingExtra: ``dask`` without the ``[cluster]`` extra installed.
    """
    config.validate()
    if config.backend == "dask":
        return _Dask(config.jobs, config.address, config.retries, config.dask_profiler)
    if config.jobs == 1:
        return _InProcess()
    return _LocalProcesses(config.jobs, config.retries)


def run_cells(
    fn: Callable,
    items: Sequence,
    keys: Sequence[str],
    config: ExecutorConfig | None = None,
    stream: CellStream | None = None,
    on_done: Callable[[int, int], None] | None = None,
) -> list[CellOutcome]:
    """Run ``fn(item)`` for every item; outcomes in input order.

    Args:
        fn: a module-level (picklable) function of one argument.
        items: picklable arguments.
        keys: one unique string per item, its name in the stream.
        config: the backend (default: two local processes).
        stream: where outcomes are written as they finish; its finished cells are reused, not run.
        on_done: ``on_done(n_done, n_total)`` after each cell (resumed ones included, at the start).

    Returns:
        One :class:`CellOutcome` per item.

    Raises:
        InputError: keys not unique or not one per item, or a bad ``config``.
    """
    config = config or ExecutorConfig()
    config.validate()
    if len(keys) != len(items) or len(set(keys)) != len(keys):
        raise InputError(f"{len(keys)} keys for {len(items)} items, or repeated keys: one unique key per item")
    n = len(items)
    outcomes: list[CellOutcome | None] = [None] * n
    finished = stream.finished if stream is not None else {}
    todo = []
    for k, (key, item) in enumerate(zip(keys, items, strict=True)):
        if key in finished:
            outcomes[k] = CellOutcome(key, finished[key], resumed=True)
        else:
            todo.append((k, item))
    done = n - len(todo)
    if done:
        LOGGER.info("resume: %d of %d cells already finished", done, n)
        if on_done is not None:
            on_done(done, n)
    if todo:
        backend = make_backend(config)
        try:
            for k, ok, payload in backend.run(fn, todo):
                out = CellOutcome(keys[k], payload) if ok else CellOutcome(keys[k], error=payload)
                if not ok:
                    LOGGER.warning("cell %s failed: %s", keys[k], payload.splitlines()[0])
                if stream is not None:
                    stream.add_result(out.key, out.value) if ok else stream.add_error(out.key, out.error)
                outcomes[k] = out
                done += 1
                if on_done is not None:
                    on_done(done, n)
        finally:
            backend.close()
    return outcomes  # type: ignore[return-value]


def run_cells_to(
    fn: Callable,
    items: Sequence,
    keys: Sequence[str],
    config: ExecutorConfig | None = None,
    stream_path=None,
    header: dict | None = None,
    resume: bool = False,
    on_done: Callable[[int, int], None] | None = None,
) -> list[CellOutcome]:
    """:func:`run_cells` with its outcomes streamed to the JSONL file ``stream_path`` (None: no stream).

    ``header`` identifies the run in the stream (:class:`~momentum_wbc.sim.cellstream.CellStream`); ``resume``
    reuses the finished cells of an existing stream of the same run.
    """
    if stream_path is None:
        return run_cells(fn, items, keys, config, on_done=on_done)
    with CellStream(stream_path, header or {}, resume=resume) as fh:
        return run_cells(fn, items, keys, config, fh, on_done)


__all__ = [
    "BACKENDS",
    "CLUSTER_EXTRA",
    "CellOutcome",
    "ExecutorConfig",
    "MissingExtra",
    "guarded_call",
    "make_backend",
    "run_cells",
    "run_cells_to",
]
