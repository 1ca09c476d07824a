"""Algorithms: ``end_to_end`` (joint allocation + network), ``fixed_allocation`` and ``knn``."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch

from coopt_beacons.allocation_spec import resolve_allocation
from coopt_beacons.evaluation import Evaluation, evaluate_knn, evaluate_network, protocol
from coopt_beacons.network import InferenceNet
from coopt_beacons.plots import plot_error_map
from coopt_beacons.propagation import LocalizationTask, RFSignalModel
from coopt_beacons.relaxation import SoftmaxRelaxation
from coopt_beacons.space import BeaconGridSpace
from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.device import resolve_device
from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.run_context import RunContext

OPTIMIZERS = ("sgd", "adam")
EVAL_SEED_OFFSET = 7919


def _beacon_parts(ctx: RunContext) -> tuple[BeaconGridSpace, LocalizationTask]:
    if not isinstance(ctx.space, BeaconGridSpace):
        raise IncompatibleComponentsError(
            f"This algorithm trains beacon allocations; space '{ctx.space.name}' is not a beacon_grid space."
        )
    task = ctx.task if isinstance(ctx.task, LocalizationTask) else LocalizationTask()
    return ctx.space, task


def _eval_generator(ctx: RunContext) -> torch.Generator:
    return torch.Generator().manual_seed(int(ctx.seed) + EVAL_SEED_OFFSET)


def _print_table(rows: list[tuple[str, dict[str, float]]]) -> None:
    print(f"{'inference':<22} {'beacons':>7} {'RMSE':>8} {'worst':>8} {'fail0.1':>8} {'fail0.2':>8}")
    for label, m in rows:
        print(f"{label:<22} {int(m['beacons']):>7} {m['rmse']:>8.4f} {m['worst_rmse']:>8.4f} "
              f"{100 * m['fail_0.1']:>7.2f}% {100 * m['fail_0.2']:>7.2f}%")


class EndToEnd(Algorithm):
    """Joint training of the beacon allocation and the inference network by SGD (section 2.3).

    Each step runs ``chunk`` SGD iterations. Schedules are written in *schedule time* (the paper's
    iteration count): iteration ``i`` of ``iterations`` is at schedule time
    ``i * schedule_length / iterations``, so a shorter run compresses the paper's whole schedule
    (temperature, switch to argmax, lambda decay, learning-rate drop) in proportion.

    Args:
        iterations: SGD iterations in total.
        batch_size: Receiver locations per iteration (one measurement each; paper: 1000).
        chunk: Iterations per algorithm step (one metrics record and checkpoint per step).
        lr: Learning rate (paper: 0.01, SGD with momentum 0.9).
        momentum: SGD momentum.
        lr_final: Learning rate after ``lr_drop_at`` (paper: 0.001).
        lr_drop_at: Schedule time of the learning-rate drop (paper: 1000k).
        schedule_length: Schedule time at the end of the run (paper: 1100k).
        optimizer: ``"sgd"`` (paper) or ``"adam"``.
        design_lr: Learning rate of the allocation weights; null = ``lr``.
        design_grad_clip: Each gradient entry of the allocation weights is clipped to this (paper: 1).
        allocation: null to learn it; or a fixed allocation (``"dense"``, ``"sparse"``, a JSON path or
            a list) of which only the network is trained.
        knn: Also evaluate kNN inference on the final allocation.
        knn_database: Size of the kNN (signal, location) database.
        knn_ks: The k tried; the best is reported.
        knn_features: ``"log"`` or ``"raw"`` signal features for kNN.
        device: Where the signal model, the network and the allocation weights live and train
            (``auto``, ``cpu``, ``cuda``, ``cuda:N``); None: the run's ``device``. Receiver locations,
            phases and noise are drawn from the run's CPU generator and moved, so a seed gives the same
            batches on every device.
    """

    plotted_metrics: ClassVar[tuple[str, ...]] = ("loss", "rmse", "entropy", "expected_beacons", "dist_loss")

    progress_unit = "iterations"

    def __init__(
        self,
        iterations: int = 5000,
        batch_size: int = 1000,
        chunk: int = 100,
        lr: float = 0.01,
        momentum: float = 0.9,
        lr_final: float = 0.001,
        lr_drop_at: float = 1_000_000,
        schedule_length: float = 1_100_000,
        optimizer: str = "sgd",
        design_lr: float | None = None,
        design_grad_clip: float = 1.0,
        allocation: str | list | None = None,
        knn: bool = False,
        knn_database: int = 20000,
        knn_ks: Sequence[int] = (1, 5, 10, 20),
        knn_features: str = "log",
        device: str | None = None,
    ) -> None:
        for label, value in (("iterations", iterations), ("batch_size", batch_size), ("chunk", chunk),
                             ("knn_database", knn_database)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"algorithm.{label} must be a positive integer; got {value!r}.")
        if optimizer not in OPTIMIZERS:
            from coopt_core.errors import did_you_mean

            raise ConfigError(f"algorithm.optimizer '{optimizer}' is unknown.{did_you_mean(optimizer, OPTIMIZERS)} "
                              f"Valid options: 'sgd', 'adam'.")
        if not (lr > 0 and lr_final > 0 and 0 <= momentum < 1 and schedule_length > 0 and design_grad_clip > 0):
            raise ConfigError("algorithm: lr and lr_final must be positive, momentum in [0, 1), schedule_length "
                              "and design_grad_clip positive.")
        ks = [int(k) for k in knn_ks]
        if not ks or min(ks) < 1 or max(ks) > knn_database:
            raise ConfigError(f"algorithm.knn_ks must be positive and at most knn_database; got {list(knn_ks)!r}.")
        self.iterations, self.batch_size, self.chunk = iterations, batch_size, chunk
        self.lr, self.momentum, self.lr_final = float(lr), float(momentum), float(lr_final)
        self.lr_drop_at, self.schedule_length = float(lr_drop_at), float(schedule_length)
        self.optimizer_name = optimizer
        self.design_lr = float(design_lr) if design_lr is not None else float(lr)
        self.design_grad_clip = float(design_grad_clip)
        self.allocation_spec = allocation
        self.knn, self.knn_database, self.knn_ks, self.knn_features = bool(knn), knn_database, ks, knn_features
        self.device_setting = device
        self.device = resolve_device(device)
        self.done = 0
        self.dist: SoftmaxRelaxation | None = None
        self.fixed: np.ndarray | None = None
        self.allocation_label = "learned"
        self._hard_alloc: np.ndarray | None = None
        self._evaluations: dict[str, Evaluation] = {}

    # -- setup ----------------------------------------------------------------------------
    def setup(self, ctx: RunContext) -> None:
        space, self.task = _beacon_parts(ctx)
        model = ctx.simulator.make_model(space, self.task)
        if not isinstance(model, RFSignalModel):
            raise IncompatibleComponentsError(
                f"Algorithm '{self.name}' needs the 'rf_propagation' simulator; '{ctx.simulator.name}' built "
                f"a {type(model).__name__}."
            )
        if self.device_setting is None:  # the runner builds algorithms before the context: read the run's here
            self.device = ctx.device
        self.model = model.to(self.device)
        self.net = ctx.make("controller", in_dim=space.channels).to(self.device)
        if not isinstance(self.net, InferenceNet):
            raise IncompatibleComponentsError(f"Algorithm '{self.name}' needs the 'inference_net' controller.")
        width, height = space.plan.extent
        self.net.set_output_offset(torch.tensor([width / 2, height / 2]))
        groups: list[dict[str, Any]] = [{"params": list(self.net.parameters()), "lr": self.lr}]
        if self.allocation_spec is None:
            dist = ctx.make("distribution", space=space)
            if not isinstance(dist, SoftmaxRelaxation):
                raise IncompatibleComponentsError(
                    f"Algorithm '{self.name}' learns the allocation through the 'softmax_relaxation' distribution; "
                    f"got '{getattr(dist, 'name', type(dist).__name__)}'. Use algorithm 'fixed_allocation' for a "
                    f"fixed allocation."
                )
            dist.to(self.device)
            dist.reset_parameters(ctx.torch_gen)
            self.dist = dist
            groups.append({"params": [dist.w], "lr": self.design_lr})
        else:
            self.fixed, self.allocation_label = resolve_allocation(space, self.allocation_spec)
        if self.optimizer_name == "sgd":
            self.opt: torch.optim.Optimizer = torch.optim.SGD(groups, lr=self.lr, momentum=self.momentum)
        else:
            self.opt = torch.optim.Adam(groups, lr=self.lr)
        self._base_lrs = [g["lr"] for g in self.opt.param_groups]

    # -- training ---------------------------------------------------------------------------
    def progress(self) -> tuple[int, int]:
        return self.done, self.iterations

    def schedule_time(self, iteration: int | None = None) -> float:
        """Schedule time of ``iteration`` (default: the next one)."""
        i = self.done if iteration is None else iteration
        return i * self.schedule_length / self.iterations

    def current_allocation(self) -> np.ndarray:
        """The hard allocation: the fixed one, or the distribution's argmax."""
        if self.fixed is not None:
            return self.fixed
        assert self.dist is not None
        return self.dist.mode()

    def _iteration(self, gen: torch.Generator) -> dict[str, float]:
        s_time = self.schedule_time()
        factor = self.lr_final / self.lr if s_time >= self.lr_drop_at else 1.0
        for group, base in zip(self.opt.param_groups, self._base_lrs):
            group["lr"] = base * factor
        locs = self.model.sample_locations(self.batch_size, gen)
        reg = None
        if self.dist is not None:
            self.dist.set_time(s_time)
        if self.dist is not None and not self.dist.hard:
            probs = self.dist.probs()
            signals = self.model(probs, locs, gen)
            reg = self.dist.regularizer(probs)
        else:
            if self._hard_alloc is None:
                self._hard_alloc = self.current_allocation()
            signals = self.model.signals_hard(self._hard_alloc, locs, gen)[0]
        pred = self.net(signals)
        mse = ((pred - locs) ** 2).sum(1).mean()
        loss = mse if reg is None else mse + reg
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.dist is not None and self.dist.w.grad is not None:
            self.dist.w.grad.clamp_(-self.design_grad_clip, self.design_grad_clip)
        self.opt.step()
        self.done += 1
        return {"loss": loss.item(), "mse": mse.item()}

    def step(self, ctx: RunContext) -> dict[str, Any]:
        n = min(self.chunk, self.iterations - self.done)
        self.net.train()
        start = time.perf_counter()
        sums: dict[str, float] = {}
        for _ in range(n):
            for k, v in self._iteration(ctx.torch_gen).items():
                sums[k] = sums.get(k, 0.0) + v
        elapsed = time.perf_counter() - start
        metrics: dict[str, Any] = {k: v / n for k, v in sums.items()}
        metrics["rmse"] = math.sqrt(metrics["mse"])
        metrics["lr"] = self.opt.param_groups[0]["lr"]
        metrics["iterations_per_s"] = n / elapsed if elapsed > 0 else 0.0
        if self.dist is not None:
            summary = self.dist.summary()
            metrics["hard"] = int(self.dist.hard)
            if not self.dist.hard:
                metrics["alpha"] = summary["alpha"]
                metrics["lambda"] = summary["lambda"]
            metrics["expected_beacons"] = summary["expected_beacons"]
            metrics["mode_beacons"] = summary["mode_beacons"]
        return metrics

    # -- checkpoints ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {"done": self.done, "net": self.net.state_dict(), "optimizer": self.opt.state_dict()}
        if self.dist is not None:
            state["dist"] = self.dist.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.done = int(state["done"])
        self.net.load_state_dict(state["net"])
        self.opt.load_state_dict(state["optimizer"])
        if self.dist is not None:
            self.dist.load_state_dict(state["dist"])  # with its schedule time, as saved
        self._hard_alloc = None
        self._evaluations = {}

    # -- results ----------------------------------------------------------------------------
    def _evaluate_all(self, ctx: RunContext) -> dict[str, Evaluation]:
        alloc = self.current_allocation()
        gen = _eval_generator(ctx)
        evals = {"network": evaluate_network(self.model, self.net, alloc, self.task, gen)}
        if self.knn:
            evals["knn"] = evaluate_knn(self.model, alloc, self.task, gen, self.knn_database, self.knn_ks,
                                        self.knn_features)
        return evals

    def _evaluate(self, ctx: RunContext, episodes: int | None, seed: int | None) -> dict[str, Any]:
        if episodes is not None or seed is not None:
            return super()._evaluate(ctx, episodes, seed)  # the test set is fixed: refuses them
        self._evaluations = self._evaluate_all(ctx)
        net = self._evaluations["network"].metrics
        out: dict[str, Any] = {"best_score": -net["rmse"], "score_name": "-rmse", "network": net}
        if "knn" in self._evaluations:
            out["knn"] = self._evaluations["knn"].metrics
        return out

    def result(self, ctx: RunContext) -> RunResult:
        if not self._evaluations:
            self._evaluations = self._evaluate_all(ctx)
        alloc = self.current_allocation()
        net_eval = self._evaluations["network"]
        rows = [(f"network ({self.allocation_label})", net_eval.metrics)]
        extra: dict[str, Any] = {
            "allocation": self.allocation_label,
            "beacons": int(np.count_nonzero(alloc)),
            "network": net_eval.metrics,
            "protocol": protocol(self.task, self.model),
            "map": ctx.space.plan.name,  # type: ignore[attr-defined]
            "channels": int(ctx.space.channels),  # type: ignore[attr-defined]
            "iterations": self.done,
        }
        if "knn" in self._evaluations:
            knn_eval = self._evaluations["knn"]
            extra["knn"] = {**knn_eval.metrics, **knn_eval.extra}
            rows.append((f"kNN, k={knn_eval.metrics['k']}", knn_eval.metrics))
        print(f"Evaluation on map '{extra['map']}' ({extra['protocol']['note']}; "
              f"{extra['protocol']['samples_per_location']} samples per location):")
        _print_table(rows)
        score = -net_eval.metrics["rmse"]
        return RunResult(best_design=alloc, best_score=score, score_name="-rmse", top_designs=[(alloc, score)],
                         extra=extra)

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        space = ctx.space
        assert isinstance(space, BeaconGridSpace)
        xy, channels = space.beacons(result.best_design)
        plots = ctx.run_dir / "plots"
        for key, ev in (self._evaluations or self._evaluate_all(ctx)).items():
            label = "network" if key == "network" else f"kNN (k={ev.metrics['k']})"
            title = (f"{space.plan.name}: {self.allocation_label}, {label} inference\n"
                     f"RMSE {ev.metrics['rmse']:.4f}, {int(ev.metrics['beacons'])} beacons")
            plot_error_map(plots / f"error_map_{key}.png", space.plan, ev, xy, channels, space.channels, title)
        designs = ctx.run_dir / "designs"
        designs.mkdir(parents=True, exist_ok=True)
        self.net.save(designs / "inference_net.pt")


class FixedAllocation(EndToEnd):
    """Train only the inference network on a fixed allocation (the handcrafted baselines of table 2.1).

    Args:
        allocation: ``"dense"`` (like the paper's A), ``"sparse"`` (like B), a JSON path or a list.
        iterations: SGD iterations.
        batch_size: Locations per iteration.
        chunk: Iterations per step.
        lr: Learning rate.
        momentum: SGD momentum.
        lr_final: Learning rate after ``lr_drop_at``.
        lr_drop_at: Schedule time of the learning-rate drop.
        schedule_length: Schedule time at the end of the run.
        optimizer: ``"sgd"`` or ``"adam"``.
        knn: Also evaluate kNN inference.
        knn_database: kNN database size.
        knn_ks: The k tried.
        knn_features: ``"log"`` or ``"raw"``.
        device: Where the model and the network train; None: the run's ``device``.
    """

    def __init__(
        self,
        allocation: str | list = "dense",
        iterations: int = 5000,
        batch_size: int = 1000,
        chunk: int = 100,
        lr: float = 0.01,
        momentum: float = 0.9,
        lr_final: float = 0.001,
        lr_drop_at: float = 1_000_000,
        schedule_length: float = 1_100_000,
        optimizer: str = "sgd",
        knn: bool = False,
        knn_database: int = 20000,
        knn_ks: Sequence[int] = (1, 5, 10, 20),
        knn_features: str = "log",
        device: str | None = None,
    ) -> None:
        if allocation is None:
            raise ConfigError(
                "algorithm 'fixed_allocation' needs an allocation: 'dense', 'sparse', a JSON path or a list."
            )
        super().__init__(iterations=iterations, batch_size=batch_size, chunk=chunk, lr=lr, momentum=momentum,
                         lr_final=lr_final, lr_drop_at=lr_drop_at, schedule_length=schedule_length,
                         optimizer=optimizer, allocation=allocation, knn=knn, knn_database=knn_database,
                         knn_ks=knn_ks, knn_features=knn_features, device=device)


class KNNBaseline(Algorithm):
    """kNN inference over a (signal, location) database on a fixed allocation; the best k is reported.

    Args:
        allocation: ``"dense"``, ``"sparse"``, a JSON path (e.g. a run's ``designs/best.json``) or a list.
        database: Number of random (signal, location) pairs in the database.
        ks: The k tried (paper: 1, 5, 10, 20).
        features: ``"log"`` or ``"raw"`` signal features.
    """

    progress_unit = "steps"

    def __init__(self, allocation: str | list = "dense", database: int = 20000,
                 ks: Sequence[int] = (1, 5, 10, 20), features: str = "log") -> None:
        if not isinstance(database, int) or database < 1:
            raise ConfigError(f"algorithm.database must be a positive integer; got {database!r}.")
        ks = [int(k) for k in ks]
        if not ks or min(ks) < 1 or max(ks) > database:
            raise ConfigError(f"algorithm.ks must be positive and at most the database size; got {ks!r}.")
        self.allocation_spec, self.database, self.ks, self.features = allocation, database, ks, features
        self.done = 0
        self._eval: Evaluation | None = None

    def setup(self, ctx: RunContext) -> None:
        space, self.task = _beacon_parts(ctx)
        self.model = ctx.simulator.make_model(space, self.task)
        self.alloc, self.label = resolve_allocation(space, self.allocation_spec)

    def progress(self) -> tuple[int, int]:
        return self.done, 1

    def step(self, ctx: RunContext) -> dict[str, Any]:
        self._eval = evaluate_knn(self.model, self.alloc, self.task, _eval_generator(ctx), self.database,
                                  self.ks, self.features)
        self.done = 1
        return {"rmse": self._eval.metrics["rmse"], "k": self._eval.metrics["k"]}

    def state_dict(self) -> dict[str, Any]:
        return {"done": self.done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.done = int(state["done"])

    def result(self, ctx: RunContext) -> RunResult:
        if self._eval is None:
            self.step(ctx)
        assert self._eval is not None
        m = self._eval.metrics
        print(f"Evaluation on map '{ctx.space.plan.name}' ({protocol(self.task, self.model)['note']}):")  # type: ignore[attr-defined]
        _print_table([(f"kNN, k={m['k']} ({self.label})", m)])
        return RunResult(best_design=self.alloc, best_score=-m["rmse"], score_name="-rmse",
                         top_designs=[(self.alloc, -m["rmse"])],
                         extra={"allocation": self.label, "beacons": int(m["beacons"]),
                                "knn": {**m, **self._eval.extra},
                                "protocol": protocol(self.task, self.model)})

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        if self._eval is None:
            return
        space = ctx.space
        assert isinstance(space, BeaconGridSpace)
        xy, channels = space.beacons(result.best_design)
        title = (f"{space.plan.name}: {self.label}, kNN (k={self._eval.metrics['k']})\n"
                 f"RMSE {self._eval.metrics['rmse']:.4f}, {int(self._eval.metrics['beacons'])} beacons")
        plot_error_map(ctx.run_dir / "plots" / "error_map_knn.png", space.plan, self._eval, xy, channels,
                       space.channels, title)
