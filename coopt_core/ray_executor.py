"""The ``ray`` executor: one Ray actor per shard of a batch, on this machine or a cluster.

Each actor builds its :class:`~coopt_core.batch.BatchWorker` once, from the shard's picklable
factory, and keeps it (compiled models, engine state) for the batch's life, as the process
executor's workers do; only method arguments and results cross the wire (a step sends the shard's
actions and receives its observations, rewards and flags).

Ray places, watches and rebuilds the actors; the calls themselves go over a direct connection from
the driver to each actor (``ray.channel=direct``, the default): the actor listens on its node with
:mod:`multiprocessing.connection` and serves its worker's calls in a thread, so a step costs what the
process executor's pipe costs rather than a Ray round trip (about 2 ms on two shared cores). A Ray
Client driver (``ray://``), which may not reach the nodes, uses Ray actor calls (``ray.channel=actor``).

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

import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing import AuthenticationError
from multiprocessing.connection import Client, Listener
from typing import TYPE_CHECKING, Any

from coopt_core.errors import ConfigError, CooptError, UnstableSimulationError
from coopt_core.executor import Executor, serve_calls, worker_reply

if TYPE_CHECKING:
    from coopt_core.batch import BatchWorker

INSTALL_HINT = "pip install 'coopt-core[ray]'"


_RELEASE_WAIT_S = 5.0
"""The longest ``RayExecutor.close`` waits for the cluster to report its actors' CPUs free again."""

_STALL_CHECK_S = 10.0
"""How long a direct connection waits for an answer before asking Ray whether the actor still lives."""

_PING_TIMEOUT_S = 10.0
"""How long an actor has to answer that question before its shard counts as lost."""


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
        channel: How calls reach the shards: ``"direct"`` (a connection from the driver to each actor),
            ``"actor"`` (Ray actor calls) or ``"auto"`` (direct, except for a Ray Client driver,
            ``ray://``, which may not reach the nodes).
    """

    address: str | None = None
    num_cpus: float = 1.0
    replay_limit: int = 100_000
    rebuild_timeout_s: float = 60.0
    channel: str = "auto"


_SETTINGS = RaySettings()
_STARTED_LOCAL = False


CHANNELS = ("auto", "direct", "actor")
"""The values of ``ray.channel`` (see :class:`RaySettings`)."""


def configure(address: str | None = None, num_cpus: float = 1.0, replay_limit: int = 100_000,
              rebuild_timeout_s: float = 60.0, channel: str = "auto") -> RaySettings:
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
    if channel not in CHANNELS:
        from coopt_core.errors import did_you_mean

        raise ConfigError(
            f"ray.channel={channel!r} is not one of {', '.join(CHANNELS)}.{did_you_mean(str(channel), CHANNELS)}"
        )
    global _SETTINGS
    _SETTINGS = RaySettings(None if address is None else str(address), float(num_cpus), int(replay_limit),
                            float(rebuild_timeout_s), str(channel))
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
        self.channel: threading.Thread | None = None

    def call(self, method: str, args: tuple) -> Any:
        return getattr(self.worker, method)(*args)

    def open_channel(self, authkey: bytes) -> tuple[str, int] | None:
        """Listen on this node for the driver's direct connection and serve the worker's calls on it
        (in a thread of this actor; the actor's Ray methods stay free for ``ping`` and ``close``).

        Returns:
            The address to connect to, or None on a node with an IPv6 address, which
            :mod:`multiprocessing.connection` cannot listen on (the driver then uses actor calls).
        """
        import ray

        host = ray.util.get_node_ip_address()
        if ":" in host:
            return None
        listener = Listener((host, 0), authkey=authkey)

        def serve() -> None:
            with listener:
                try:
                    conn = listener.accept()
                except (OSError, EOFError, AuthenticationError):
                    return
            with conn:
                serve_calls(conn, self.worker)

        self.channel = threading.Thread(target=serve, name="coopt-shard-channel", daemon=True)
        self.channel.start()
        address: tuple[str, int] = listener.address
        return address

    def ping(self) -> int:
        """Answer that the actor lives, with its process id."""
        return os.getpid()

    def close(self) -> None:
        if self.channel is not None:
            self.channel.join(timeout=10)  # the driver has sent its last call and closed
        self.worker.close()


class _Lost(Exception):
    """The actor of a shard (its process or its node) is gone."""


class _ActorLink:
    """Calls to a shard as Ray actor method calls (through the raylets and the object store)."""

    def __init__(self, ray: Any, actor: Any) -> None:
        self.ray, self.actor, self.ref = ray, actor, None

    def send(self, method: str, args: tuple) -> None:
        self.ref = self.actor.call.remote(method, args)

    def receive(self) -> Any:
        try:
            return self.ray.get(self.ref)
        except self.ray.exceptions.RayTaskError as exc:  # the worker raised: not a lost worker
            raise UnstableSimulationError(f"A simulation worker failed: {exc}") from None
        except self.ray.exceptions.RayActorError:
            raise _Lost from None

    def close(self) -> None:
        pass


class _DirectLink:
    """Calls to a shard over a direct connection to its actor, which costs what the process executor's
    pipe costs instead of a Ray round trip. A broken connection, or an actor that no longer answers
    Ray's ``ping`` while a call is outstanding, is a lost worker."""

    def __init__(self, ray: Any, actor: Any, conn: Any) -> None:
        self.ray, self.actor, self.conn, self.broken = ray, actor, conn, False

    def send(self, method: str, args: tuple) -> None:
        try:
            self.conn.send((method, args))
        except OSError:
            self.broken = True  # found by receive, which rebuilds the shard

    def receive(self) -> Any:
        if self.broken:
            raise _Lost
        try:
            while not self.conn.poll(_STALL_CHECK_S):  # a long call, or a node gone without a word
                try:
                    self.ray.get(self.actor.ping.remote(), timeout=_PING_TIMEOUT_S)
                except (self.ray.exceptions.RayActorError, self.ray.exceptions.GetTimeoutError):
                    raise _Lost from None
            return worker_reply(self.conn.recv())
        except (EOFError, OSError):
            raise _Lost from None

    def close(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.conn.close()


class RayExecutor(Executor):
    """One Ray actor per shard (see the module docstring for placement, channels and lost workers)."""

    def __init__(self) -> None:
        self.ray = ensure_started()
        self.settings = _SETTINGS
        self.direct = self.settings.channel == "direct" or (
            self.settings.channel == "auto" and not str(self.settings.address or "").startswith("ray://"))
        """Whether calls go over direct connections (``ray.channel``); Ray Client drivers use actor calls."""
        self._authkey = os.urandom(32)
        self.factories: list[Callable[[], BatchWorker]] = []
        self.actors: list[Any] = []
        self.links: list[_ActorLink | _DirectLink] = []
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

    def _open(self, actors: list[Any], timeout: float) -> list[_ActorLink | _DirectLink] | None:
        """Links to freshly spawned actors once their workers are built; None if some did not start in time.

        Raises:
            UnstableSimulationError: When a factory raised.
            ray.exceptions.RayActorError: When an actor died before it was built.
        """
        if self.direct:
            refs = [a.open_channel.remote(self._authkey) for a in actors]
        else:
            refs = [a.call.remote("sizes", ()) for a in actors]
        _, pending = self.ray.wait(refs, num_returns=len(refs), timeout=timeout)
        if pending:
            return None
        try:
            replies = self.ray.get(refs)
        except self.ray.exceptions.RayTaskError as exc:  # the factory raised: not a lost worker
            raise UnstableSimulationError(f"A simulation worker failed: {exc}") from None
        if not self.direct:
            return [_ActorLink(self.ray, a) for a in actors]
        return [_ActorLink(self.ray, a) if address is None else
                _DirectLink(self.ray, a, Client(tuple(address), authkey=self._authkey))
                for a, address in zip(actors, replies)]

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
        links = self._open(self.actors, self.settings.rebuild_timeout_s)
        if links is None:
            count = len(self.actors)
            self.close()
            raise WorkerLostError(
                f"Some of the {count} shard workers did not start on the Ray cluster within "
                f"ray.rebuild_timeout_s={self.settings.rebuild_timeout_s:g} s. The run stopped after its last "
                "checkpoint; check the cluster ('ray status') and continue it with 'coopt resume RUN_DIR' (or raise "
                "ray.rebuild_timeout_s)."
            )
        self.links = links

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
        self.links[index].close()
        try:  # a stalled actor would keep its CPUs; a dead one is gone already
            self.ray.kill(self.actors[index])
        except Exception:  # noqa: BLE001
            pass
        deadline = time.monotonic() + self.settings.rebuild_timeout_s
        while True:
            actor = self._spawn(self.factories[index])
            try:
                links = self._open([actor], max(0.1, deadline - time.monotonic()))
                if links is None:
                    raise WorkerLostError(
                        f"The Ray worker of shard {index} was lost and no live node took its shard within "
                        f"ray.rebuild_timeout_s={self.settings.rebuild_timeout_s:g} s. The run stopped after its "
                        "last checkpoint; continue it with 'coopt resume RUN_DIR' once the cluster has capacity."
                    )
                for method, args in log:  # back to the state the lost worker had
                    links[0].send(method, args)
                    links[0].receive()
                break
            except (self.ray.exceptions.RayActorError, _Lost):
                if time.monotonic() > deadline:
                    raise WorkerLostError(
                        f"The Ray worker of shard {index} was lost and could not be rebuilt on a live node "
                        f"within {self.settings.rebuild_timeout_s:g} s. The run stopped after its last checkpoint; "
                        "continue it with 'coopt resume RUN_DIR'."
                    ) from None
        self.actors[index], self.links[index] = actor, links[0]
        self.rebuilt += 1

    # -- Executor ------------------------------------------------------------------------------
    def call(self, method: str, args: Sequence[tuple]) -> list[Any]:
        for link, a in zip(self.links, args):
            link.send(method, tuple(a))
        out = [self._receive(i, method, tuple(a)) for i, a in enumerate(args)]
        for i, a in enumerate(args):
            self._record(i, method, tuple(a))
        return out

    def _receive(self, index: int, method: str, args: tuple) -> Any:
        """The answer of shard ``index`` to the call just sent; a lost worker is rebuilt and asked again."""
        while True:
            try:
                return self.links[index].receive()
            except _Lost:
                self._rebuild(index)
                self.links[index].send(method, args)

    def call_one(self, index: int, method: str, args: tuple) -> Any:
        self.links[index].send(method, tuple(args))
        out = self._receive(index, method, tuple(args))
        self._record(index, method, tuple(args))
        return out

    def close(self) -> None:
        """Close the shards and return once the cluster has their CPUs back (a batch made next, such as
        the next evaluation, then reserves CPUs of its own instead of sharing ones about to be freed)."""
        if not self.actors:
            return
        free_before = float(self.ray.available_resources().get("CPU", 0.0))
        for link in self.links:
            link.close()
        for actor in self.actors:
            try:
                self.ray.get(actor.close.remote(), timeout=10)
            except Exception:  # noqa: BLE001 - a lost worker has nothing left to close
                pass
            self.ray.kill(actor)
        self.actors, self.links, self.factories, self.logs = [], [], [], []
        total = float(self.ray.cluster_resources().get("CPU", 0.0))
        expected, self.held_cpus = min(total, free_before + self.held_cpus), 0.0
        deadline = time.monotonic() + _RELEASE_WAIT_S
        while float(self.ray.available_resources().get("CPU", 0.0)) < expected - 1e-6 and \
                time.monotonic() < deadline:
            time.sleep(0.02)

    @property
    def num_workers(self) -> int:
        return len(self.actors)
