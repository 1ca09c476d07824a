"""Where batched simulation runs: a small executor interface and its local implementations.

An executor hosts one worker (a :class:`~coopt_core.batch.BatchWorker`) per shard of a batch and
calls the same method on all of them at once. Only :class:`~coopt_core.batch.ShardedDesignBatchEnv`
uses it; simulators pick one by name (``sim.executor``) through :func:`executor_for`, and algorithms
never see it. A remote backend implements the same methods (``start`` creates the workers where
they run, ``call`` broadcasts a method call and gathers the results in order). The methods called
are the worker's public ones, ``snapshot`` and ``restore`` of a batch snapshot included, so a
backend that forwards calls by name supports snapshots as it is.
"""

from __future__ import annotations

import abc
import multiprocessing as mp
import os
import traceback
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from coopt_core.errors import ConfigError, UnstableSimulationError
from coopt_core.threads import free_cores

if TYPE_CHECKING:
    from coopt_core.batch import BatchWorker

__all__ = ["EXECUTORS", "Executor", "InlineExecutor", "ProcessExecutor", "executor_for", "free_cores"]


class Executor(abc.ABC):
    """Hosts workers and broadcasts method calls to them."""

    @abc.abstractmethod
    def start(self, factories: Sequence[Callable[[], BatchWorker]]) -> None:
        """Create one worker per factory (factories must be picklable for remote executors)."""

    @abc.abstractmethod
    def call(self, method: str, args: Sequence[tuple]) -> list[Any]:
        """Call ``worker.method(*args[i])`` on every worker ``i`` concurrently; return the results in order."""

    @abc.abstractmethod
    def call_one(self, index: int, method: str, args: tuple) -> Any:
        """Call ``method(*args)`` on worker ``index`` only."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop the workers."""

    @property
    @abc.abstractmethod
    def num_workers(self) -> int:
        """Number of workers."""

    def default_workers(self) -> int:
        """How many workers a batch gets when the simulator does not say (``workers: null``): the
        cores free on this machine now; a cluster's executor counts the cluster's."""
        return free_cores()


class InlineExecutor(Executor):
    """Runs the workers in this process, one after the other (no parallelism, no IPC)."""

    def __init__(self) -> None:
        self.workers: list[BatchWorker] = []

    def start(self, factories: Sequence[Callable[[], BatchWorker]]) -> None:
        self.workers = [f() for f in factories]

    def call(self, method: str, args: Sequence[tuple]) -> list[Any]:
        return [getattr(w, method)(*a) for w, a in zip(self.workers, args)]

    def call_one(self, index: int, method: str, args: tuple) -> Any:
        return getattr(self.workers[index], method)(*args)

    def close(self) -> None:
        for w in self.workers:
            w.close()
        self.workers = []

    @property
    def num_workers(self) -> int:
        return len(self.workers)


def serve_calls(conn: Any, worker: BatchWorker) -> None:
    """Answer ``(method, args)`` messages on ``conn`` with ``("ok", result)`` or ``("error", text)``
    until ``None`` arrives or the other end goes away (the loop of every worker that is not inline)."""
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            break
        if msg is None:
            break
        method, args = msg
        try:
            reply: tuple[str, Any] = ("ok", getattr(worker, method)(*args))
        except BaseException as exc:  # noqa: BLE001 - reported to the caller
            reply = ("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        try:
            conn.send(reply)
        except OSError:  # the caller went away
            break


def worker_reply(reply: tuple[str, Any]) -> Any:
    """The result in a reply of :func:`serve_calls`.

    Raises:
        UnstableSimulationError: When the worker raised.
    """
    status, value = reply
    if status != "ok":
        raise UnstableSimulationError(f"A simulation worker failed: {value}")
    return value


def _serve(conn: Any, factory: Callable[[], BatchWorker]) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover
        pass
    try:
        worker = factory()
        conn.send(("ok", None))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"))
        return
    serve_calls(conn, worker)
    worker.close()


class ProcessExecutor(Executor):
    """One local worker process per shard, talking over pipes.

    Args:
        start_method: ``multiprocessing`` start method; ``"fork"`` starts fastest on Linux,
            ``"spawn"``/``"forkserver"`` are safe with threaded parents.
    """

    def __init__(self, start_method: str | None = None) -> None:
        methods = mp.get_all_start_methods()
        if start_method is None:
            start_method = "fork" if "fork" in methods else "spawn"
        if start_method not in methods:
            from coopt_core.errors import did_you_mean

            raise ConfigError(
                f"Unknown start method '{start_method}'.{did_you_mean(start_method, methods)} Options: {methods}."
            )
        self.ctx: Any = mp.get_context(start_method)  # a start-method context (typeshed lacks Process on it)
        self.conns: list[Any] = []
        self.procs: list[Any] = []

    def start(self, factories: Sequence[Callable[[], BatchWorker]]) -> None:
        for f in factories:
            parent, child = self.ctx.Pipe()
            proc = self.ctx.Process(target=_serve, args=(child, f), daemon=True)
            proc.start()
            child.close()
            self.conns.append(parent)
            self.procs.append(proc)
        for c in self.conns:
            worker_reply(c.recv())

    def call(self, method: str, args: Sequence[tuple]) -> list[Any]:
        for c, a in zip(self.conns, args):
            c.send((method, a))
        return [worker_reply(c.recv()) for c in self.conns]

    def call_one(self, index: int, method: str, args: tuple) -> Any:
        self.conns[index].send((method, args))
        return worker_reply(self.conns[index].recv())

    def close(self) -> None:
        for c in self.conns:
            try:
                c.send(None)
            except (OSError, BrokenPipeError):
                pass
        for proc in self.procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
        for c in self.conns:
            c.close()
        self.conns, self.procs = [], []

    @property
    def num_workers(self) -> int:
        return len(self.procs)

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


def _ray_executor() -> Executor:
    from coopt_core.ray_executor import RayExecutor  # Ray is an optional extra: imported when asked for

    return RayExecutor()


EXECUTORS: dict[str, Callable[[], Executor]] = {"inline": InlineExecutor, "process": ProcessExecutor,
                                                "ray": _ray_executor}
"""The executors every episodic simulator offers, by the name ``sim.executor`` gives (``ray``: one Ray
actor per shard, :mod:`coopt_core.ray_executor`)."""


def executor_for(name: str) -> Executor:
    """A new executor of kind ``name`` (a key of :data:`EXECUTORS`).

    Raises:
        UnknownComponentError: For another name, listing the valid ones.
    """
    if name not in EXECUTORS:
        from coopt_core.errors import unknown_name

        raise unknown_name("executor", name, EXECUTORS, hint="Set it with sim.executor=NAME.")
    return EXECUTORS[name]()
