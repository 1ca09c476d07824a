"""The ``ray`` executor: one Ray actor per shard of a batch, on this machine or a cluster.

Each actor builds its :class:`~coopt_core.batch.BatchWorker` once, from the shard's picklable
factory, and keeps it (compiled models, engine state) for the batch's life, as the process
executor's workers do; only method arguments and results cross the wire (a step sends the shard's
actions and receives its observations, rewards and flags).

Where Ray runs is set once per process with :func:`configure` (the runner does it from the run
config's ``ray`` node): ``address`` None starts a local Ray for the run (:func:`shutdown` stops it
after the run), ``"auto"`` or ``"ray://host:port"`` joins an existing cluster. Actors ask for
``num_cpus`` each and are spread over the nodes; a batch made while another holds the CPUs (an
evaluation during training) shares them instead of waiting.

Lost workers: a worker is deterministic given its factory and the calls it received, so the
executor keeps each shard's calls since its last ``reset`` or ``restore`` of a snapshot (at most
``replay_limit`` steps). When an actor dies (its process or its node), the shard is rebuilt on a
live node and the calls are replayed, which puts it in the state it had; the interrupted call is
then made again, so the run ends as an undisturbed one would. Without a live node, or past the
replay limit, the call raises :class:`WorkerLostError` (a :class:`~coopt_core.errors.CooptError`:
the run stops after its last checkpoint and ``coopt resume`` continues it).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from coopt_core.errors import ConfigError, CooptError, UnstableSimulationError
from coopt_core.executor import Executor

if TYPE_CHECKING:
    from coopt_core.batch import BatchWorker

INSTALL_HINT = "pip install 'coopt-core[ray]'"


_RELEASE_WAIT_S = 5.0
"""The longest ``RayExecutor.close`` waits for the cluster to report its actors' CPUs free again."""


class WorkerLostError(CooptError):
    """A Ray worker died and its shard could not be rebuilt."""


@dataclass
class RaySettings:
    """Where and how the ``ray`` executor runs (see :func:`configure`).

    Attributes:
        address: None: a local Ray started for the run; ``"auto"`` or ``"ray://host:port"``: a cluster.
        num_cpus: CPUs each shard's actor reserves.
        replay_limit: Most steps of a shard kept for rebuilding it after a lost worker.
        rebuild_timeout_s: How long to wait for a live node to host a rebuilt shard.
    """

    address: str | None = None
    num_cpus: float = 1.0
    replay_limit: int = 100_000
    rebuild_timeout_s: float = 60.0


_SETTINGS = RaySettings()
_STARTED_LOCAL = False


def configure(address: str | None = None, num_cpus: float = 1.0, replay_limit: int = 100_000,
              rebuild_timeout_s: float = 60.0) -> RaySettings:
    """Set where the ``ray`` executor runs, for this process.

    Raises:
        ConfigError: For a malformed address or a non-positive number.
    """
    if address is not None and not (address == "auto" or str(address).startswith("ray://")
                                    or ":" in str(address)):
        raise ConfigError(f"ray.address must be null (a local Ray), 'auto' or 'ray://host:port'; got {address!r}.")
    if not num_cpus > 0 or int(replay_limit) < 0 or not rebuild_timeout_s > 0:
        raise ConfigError(
            f"ray.num_cpus ({num_cpus}) and ray.rebuild_timeout_s ({rebuild_timeout_s}) must be > 0 and "
            f"ray.replay_limit ({replay_limit}) >= 0."
        )
    global _SETTINGS
    _SETTINGS = RaySettings(None if address is None else str(address), float(num_cpus), int(replay_limit),
                            float(rebuild_timeout_s))
    return _SETTINGS


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError(f"sim.executor=ray needs Ray, which is not installed: {INSTALL_HINT}.") from None
    return ray


def ensure_started() -> Any:
    """Connect to Ray as configured (starting a local one if needed); return the ``ray`` module."""
    global _STARTED_LOCAL
    ray = _ray()
    if not ray.is_initialized():
        if _SETTINGS.address is None:
            # "local": a new Ray of our own, never one another process left running on this machine
            ray.init(address="local", include_dashboard=False, log_to_driver=False, configure_logging=False)
            _STARTED_LOCAL = True
        else:
            try:
                ray.init(address=_SETTINGS.address, log_to_driver=False, configure_logging=False)
            except ConnectionError as exc:
                raise ConfigError(f"Cannot reach the Ray cluster at ray.address={_SETTINGS.address!r}: {exc}") from None
    return ray


def shutdown() -> None:
    """Stop the local Ray this process started (a cluster joined by address is left running)."""
    global _STARTED_LOCAL
    if _STARTED_LOCAL:
        _ray().shutdown()
        _STARTED_LOCAL = False


class _ShardActor:
    """The actor body: one worker, built where the actor runs."""

    def __init__(self, factory: Callable[[], BatchWorker]) -> None:
        import os

        os.environ.setdefault("OMP_NUM_THREADS", "1")
        self.worker = factory()

    def call(self, method: str, args: tuple) -> Any:
        return getattr(self.worker, method)(*args)

    def close(self) -> None:
        self.worker.close()


class RayExecutor(Executor):
    """One Ray actor per shard (see the module docstring for placement and lost workers)."""

    def __init__(self) -> None:
        self.ray = ensure_started()
        self.settings = _SETTINGS
        self.factories: list[Callable[[], BatchWorker]] = []
        self.actors: list[Any] = []
        self.logs: list[list[tuple[str, tuple]] | None] = []
        self.rebuilt = 0
        """Shards rebuilt after a lost worker (for tests and run records)."""
        self.held_cpus = 0.0
        """CPUs this batch's actors reserve (0 when it shares another batch's)."""

    # -- actors --------------------------------------------------------------------------------
    def _spawn(self, factory: Callable[[], BatchWorker], num_cpus: float | None = None) -> Any:
        cpus = self.settings.num_cpus if num_cpus is None else num_cpus
        cls = self.ray.remote(num_cpus=cpus, scheduling_strategy="SPREAD", max_restarts=0)(_ShardActor)
        return cls.remote(factory)

    def _get(self, refs: list[Any]) -> list[Any]:
        try:
            return list(self.ray.get(refs))
        except self.ray.exceptions.RayTaskError as exc:  # the worker raised: not a lost worker
            raise UnstableSimulationError(f"A simulation worker failed: {exc}") from None

    def default_workers(self) -> int:
        """The shards the cluster's CPUs hold at ``num_cpus`` each."""
        cpus = float(self.ray.cluster_resources().get("CPU", 1.0))
        return max(1, int(cpus // self.settings.num_cpus))

    def start(self, factories: Sequence[Callable[[], BatchWorker]]) -> None:
        self.factories = list(factories)
        need = len(self.factories) * self.settings.num_cpus
        total = float(self.ray.cluster_resources().get("CPU", 0.0))
        if need > total:
            raise ConfigError(
                f"The Ray cluster cannot place {len(self.factories)} shard workers of {self.settings.num_cpus:g} CPU "
                f"each: it has {total:g} CPUs. Ask for fewer shards (sim.workers=N, or null for as many as the "
                "cluster holds) or fewer CPUs each (ray.num_cpus)."
            )
        # CPUs held by another batch of this run (an evaluation while training goes on) are shared
        # rather than waited for
        share = need > float(self.ray.available_resources().get("CPU", 0.0))
        self.actors = [self._spawn(f, num_cpus=0 if share else None) for f in self.factories]
        self.held_cpus = 0.0 if share else need
        self.logs = [[] for _ in self.factories]
        refs = [a.call.remote("sizes", ()) for a in self.actors]
        ready, pending = self.ray.wait(refs, num_returns=len(refs), timeout=self.settings.rebuild_timeout_s)
        if pending:
            self.close()
            raise WorkerLostError(
                f"{len(pending)} of {len(refs)} shard workers did not start on the Ray cluster within "
                f"ray.rebuild_timeout_s={self.settings.rebuild_timeout_s:g} s. The run stopped after its last "
                "checkpoint; check the cluster ('ray status') and continue it with 'coopt resume RUN_DIR' (or raise "
                "ray.rebuild_timeout_s)."
            )
        self._get(refs)  # built, or the factory's error

    def _record(self, index: int, method: str, args: tuple) -> None:
        log = self.logs[index]
        if method in ("reset", "sizes", "restore"):  # the worker's state no longer depends on earlier calls
            self.logs[index] = [(method, args)]
        elif log is not None and method == "step":
            log.append((method, args))
            if len(log) > self.settings.replay_limit:
                self.logs[index] = None  # too long to replay: a lost worker now ends the run

    def _rebuild(self, index: int) -> None:
        log = self.logs[index]
        if log is None:
            raise WorkerLostError(
                f"The Ray worker of shard {index} was lost more than ray.replay_limit="
                f"{self.settings.replay_limit} steps after the batch's last reset, so it cannot be rebuilt. "
                "The run stopped after its last checkpoint; continue it with 'coopt resume RUN_DIR' "
                "(raise ray.replay_limit to rebuild lost workers later in a batch)."
            )
        deadline = time.monotonic() + self.settings.rebuild_timeout_s
        while True:
            actor = self._spawn(self.factories[index])
            try:
                ready, _ = self.ray.wait([actor.call.remote("sizes", ())], timeout=max(
                    0.1, deadline - time.monotonic()))
                if not ready:
                    raise WorkerLostError(
                        f"The Ray worker of shard {index} was lost and no live node took its shard within "
                        f"ray.rebuild_timeout_s={self.settings.rebuild_timeout_s:g} s. The run stopped after its "
                        "last checkpoint; continue it with 'coopt resume RUN_DIR' once the cluster has capacity."
                    )
                self.ray.get(ready)
                for method, args in log:
                    self.ray.get(actor.call.remote(method, args))
                break
            except self.ray.exceptions.RayActorError:
                if time.monotonic() > deadline:
                    raise WorkerLostError(
                        f"The Ray worker of shard {index} was lost and could not be rebuilt on a live node "
                        f"within {self.settings.rebuild_timeout_s:g} s. The run stopped after its last checkpoint; "
                        "continue it with 'coopt resume RUN_DIR'."
                    ) from None
        self.actors[index] = actor
        self.rebuilt += 1

    # -- Executor ------------------------------------------------------------------------------
    def call(self, method: str, args: Sequence[tuple]) -> list[Any]:
        refs = [a.call.remote(method, tuple(x)) for a, x in zip(self.actors, args)]
        try:
            out = self._get(refs)  # one wait for every shard: the common case
        except self.ray.exceptions.RayActorError:  # a lost worker: rebuild it, take the others as they are
            out = [self._call_with_rebuild(i, ref, method, tuple(args[i])) for i, ref in enumerate(refs)]
        for i in range(len(refs)):
            self._record(i, method, tuple(args[i]))
        return out

    def _call_with_rebuild(self, index: int, ref: Any, method: str, args: tuple) -> Any:
        while True:
            try:
                return self._get([ref])[0]
            except self.ray.exceptions.RayActorError:
                self._rebuild(index)
                ref = self.actors[index].call.remote(method, args)

    def call_one(self, index: int, method: str, args: tuple) -> Any:
        out = self._call_with_rebuild(index, self.actors[index].call.remote(method, tuple(args)), method, tuple(args))
        self._record(index, method, tuple(args))
        return out

    def close(self) -> None:
        """Close the shards and return once the cluster has their CPUs back (a batch made next, such as
        the next evaluation, then reserves CPUs of its own instead of sharing ones about to be freed)."""
        if not self.actors:
            return
        free_before = float(self.ray.available_resources().get("CPU", 0.0))
        for actor in self.actors:
            try:
                self.ray.get(actor.close.remote(), timeout=10)
            except Exception:  # noqa: BLE001 - a lost worker has nothing left to close
                pass
            self.ray.kill(actor)
        self.actors, self.factories, self.logs = [], [], []
        total = float(self.ray.cluster_resources().get("CPU", 0.0))
        expected, self.held_cpus = min(total, free_before + self.held_cpus), 0.0
        deadline = time.monotonic() + _RELEASE_WAIT_S
        while float(self.ray.available_resources().get("CPU", 0.0)) < expected - 1e-6 and \
                time.monotonic() < deadline:
            time.sleep(0.02)

    @property
    def num_workers(self) -> int:
        return len(self.actors)
