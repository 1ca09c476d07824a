"""The runner: builds a run's components from its config and drives the algorithm.

Run directory layout::

    config.yaml        resolved config (enough to reproduce or resume the run)
    metrics.jsonl      one record per iteration
    summary.json       best design, score, budget used, wall time, seed, versions
    checkpoints/       state.pt (tensors, loaded with weights_only) + state.json (progress, RNG-free data),
                       plus kept copies at_<progress>.pt at the fractions of ``keep_checkpoints``
    designs/           best.json, top_k.json, plus simulator-native exports
    plots/             pictures
"""

from __future__ import annotations

import importlib.metadata
import json
import platform
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf, open_dict

from coopt_core import hookspecs, ray_executor
from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.checkpoint import (
    load_tensors,
    restore_rng_state,
    rng_state,
    save_tensors,
    to_jsonable,
    write_json,
)
from coopt_core.errors import ConfigError, CooptError
from coopt_core.metrics import MetricsWriter, read_metrics
from coopt_core.plots import plot_metrics, plot_sampled_returns, plot_weighted_returns
from coopt_core.progress import ProgressBar
from coopt_core.registry import Registry, get_registry
from coopt_core.run_context import RunContext
from coopt_core.threads import configure_threads

CHECKPOINT = "checkpoints/state.pt"
REQUIRED_GROUPS = ("space", "sim", "algorithm")


def build_context(cfg: DictConfig, run_dir: Path, registry: Registry | None = None) -> RunContext:
    """Build the space, task and simulator named in ``cfg``, check they fit, seed the generators."""
    registry = registry or get_registry()
    for group in REQUIRED_GROUPS:
        if group not in cfg or cfg[group] is None:
            raise ConfigError(
                f"The run config has no '{group}'. Add '+{group}=NAME'; options: "
                f"{', '.join(registry.names(group)) or '(none installed)'}."
            )
    space = registry.create_from_config("space", cfg.space)
    task_node = cfg.get("task")
    if task_node is None:
        from coopt_core.task import Task

        task = Task()
    else:
        task = registry.create_from_config("task", task_node)
    sim = registry.create_from_config("sim", cfg.sim)
    sim.check_compatible(space, task)
    seed = int(cfg.seed)
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    import random

    random.seed(seed)
    return RunContext(cfg, space, sim, task, seed, np.random.default_rng(seed), gen, run_dir, registry)


def package_versions() -> dict[str, str]:
    """Versions of coopt, its plugins and main dependencies, for ``summary.json``."""
    names = ["coopt-core", *_requirements("coopt-core")]
    for ep in importlib.metadata.entry_points(group=hookspecs.PROJECT):
        if ep.dist is not None:  # each plugin and what it depends on (its engine, e.g. mujoco)
            names += [ep.dist.name, *_requirements(ep.dist.name)]
    out = {"python": platform.python_version()}
    for name in dict.fromkeys(names):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return out


def _requirements(dist: str) -> list[str]:
    """Names of the packages distribution ``dist`` requires (extras left out)."""
    try:
        requires = importlib.metadata.requires(dist) or []
    except importlib.metadata.PackageNotFoundError:
        return []
    return [m.group(0) for r in requires if "extra ==" not in r and (m := re.match(r"[A-Za-z0-9_.\-]+", r))]


class Run:
    """One run in one directory: start fresh or resume from its last checkpoint.

    Args:
        cfg: The resolved run config.
        run_dir: The run directory.
        registry: The plugin registry (default: the installed plugins).
    """

    def __init__(self, cfg: DictConfig, run_dir: Path, registry: Registry | None = None) -> None:
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.registry = registry or get_registry()

    def _build(self) -> tuple[RunContext, Algorithm]:
        threads = configure_threads(self.cfg.get("threads"))
        if self.cfg.get("threads") is None:
            # Results depend on the thread count (float summation order): record the one used, so
            # that a resumed or re-run copy of this config computes the same numbers.
            with open_dict(self.cfg):
                self.cfg.threads = threads
        if self.cfg.get("ray") is not None:  # where sim.executor=ray runs (nothing starts until a batch asks)
            ray_executor.configure(**OmegaConf.to_container(self.cfg.ray, resolve=True))  # type: ignore[arg-type]
        ctx = build_context(self.cfg, self.run_dir, self.registry)
        algo = self.registry.create_from_config("algorithm", self.cfg.algorithm)
        algo.setup(ctx)
        return ctx, algo

    def execute(self, resume: bool = False, max_iterations: int | None = None) -> RunResult | None:
        """Run to the end of the budget (or ``max_iterations`` more iterations, for tests).

        Returns:
            The result, or None when stopped early by ``max_iterations``.
        """
        keep = keep_fractions(self.cfg.get("keep_checkpoints"))
        self.run_dir.mkdir(parents=True, exist_ok=True)
        ctx, algo = self._build()
        iteration, wall = 0, 0.0
        writer = MetricsWriter(self.run_dir / "metrics.jsonl")
        ckpt = self.run_dir / CHECKPOINT
        if resume and ckpt.exists():
            state = load_tensors(ckpt)
            algo.load_state_dict(state["algorithm"])
            restore_rng_state(state["rng"], ctx.np_rng, ctx.torch_gen)
            iteration, wall = int(state["iteration"]), float(state["wall_time"])
            writer.truncate(iteration)
        else:
            if (self.run_dir / "metrics.jsonl").exists():
                (self.run_dir / "metrics.jsonl").unlink()
            (self.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(self.cfg, resolve=True))
        bar = ProgressBar(algo, enabled=bool(self.cfg.get("progress", True)) and sys.stderr.isatty())
        every = max(1, int(self.cfg.get("checkpoint_every", 1)))
        done_here = 0
        start = time.perf_counter() - wall
        try:
            while not algo.finished:
                if max_iterations is not None and done_here >= max_iterations:
                    return None
                metrics = algo.step(ctx)
                iteration += 1
                done_here += 1
                done, total = algo.progress()
                record = {"iteration": iteration, "progress": done, "wall_time": time.perf_counter() - start}
                writer.write({**record, **metrics})
                bar.update(metrics)
                due_keeps = [f for f in keep if done >= f * total and not self._kept(f).exists()]
                if iteration % every == 0 or algo.finished or due_keeps:
                    self._checkpoint(ctx, algo, iteration, time.perf_counter() - start)
                for fraction in due_keeps:
                    save_tensors(self._kept(fraction), load_tensors(self.run_dir / CHECKPOINT))
        finally:
            bar.close()
            ray_executor.shutdown()  # a local Ray started for this run; a cluster keeps running
        result = algo.result(ctx)
        self._finish(ctx, algo, result, iteration, time.perf_counter() - start)
        return result

    def _kept(self, fraction: float) -> Path:
        return self.run_dir / "checkpoints" / f"at_{fraction:.4g}.pt"

    def kept_checkpoints(self) -> dict[float, Path]:
        """The kept checkpoints of ``keep_checkpoints`` that exist, by progress fraction."""
        found = {f: self._kept(f) for f in keep_fractions(self.cfg.get("keep_checkpoints"))}
        return {f: p for f, p in found.items() if p.exists()}

    def _checkpoint(self, ctx: RunContext, algo: Algorithm, iteration: int, wall: float) -> None:
        save_tensors(
            self.run_dir / CHECKPOINT,
            {"iteration": iteration, "wall_time": wall, "algorithm": algo.state_dict(),
             "rng": rng_state(ctx.np_rng, ctx.torch_gen)},
        )
        done, total = algo.progress()
        write_json(self.run_dir / "checkpoints" / "state.json",
                   {"iteration": iteration, "progress": done, "total": total, "wall_time": wall})

    def _finish(self, ctx: RunContext, algo: Algorithm, result: RunResult, iteration: int, wall: float) -> None:
        space = ctx.space
        designs = self.run_dir / "designs"
        designs.mkdir(parents=True, exist_ok=True)
        write_json(designs / "best.json", {"space": space.name, "design": space.to_json(result.best_design),
                                           "score": result.best_score, "score_name": result.score_name})
        write_json(designs / "top_k.json", [
            {"design": space.to_json(d), "score": s} for d, s in result.top_designs
        ])
        exported = ctx.simulator.export(space, result.best_design, designs / "best")
        done, total = algo.progress()
        summary: dict[str, Any] = {
            "space": space.name,
            "sim": ctx.simulator.name,
            "task": ctx.task.name,
            "algorithm": algo.name,
            **{g: str(self.cfg[g].name) for g in ("trainer", "distribution", "controller") if self.cfg.get(g)},
            "seed": ctx.seed,
            "budget": str(self.cfg.budget.name),
            "best_design": space.to_json(result.best_design),
            "best_score": result.best_score,
            "score_name": result.score_name,
            "budget_used": {"unit": algo.progress_unit, "done": done, "total": total, "iterations": iteration},
            "wall_time_s": round(wall, 3),
            "exports": [str(p.relative_to(self.run_dir)) for p in exported],
            "versions": package_versions(),
            **to_jsonable(result.extra),
        }
        write_json(self.run_dir / "summary.json", summary)
        algo.write_artifacts(ctx, result)
        self.report(algo.progress_unit, algo.plotted_metrics)

    def report(self, unit: str = "iterations", preferred: Sequence[str] = ()) -> list[Path]:
        """(Re)draw the generic plots from ``metrics.jsonl`` (``preferred``: metrics drawn first)."""
        out = [plot_metrics(self.run_dir, unit, preferred=preferred), plot_sampled_returns(self.run_dir),
               plot_weighted_returns(self.run_dir)]
        return [p for p in out if p is not None]

    def load_finished(self, checkpoint: Path | None = None) -> tuple[RunContext, Algorithm]:
        """Rebuild a run's components and load a checkpoint (for ``coopt eval`` and ``report``).

        Args:
            checkpoint: The checkpoint file; default: the run's last one (``checkpoints/state.pt``).
                A kept one (see :meth:`kept_checkpoints`) restores the run as it was at that point.
        """
        ckpt = Path(checkpoint) if checkpoint is not None else self.run_dir / CHECKPOINT
        if not ckpt.exists():
            raise CooptError(f"'{self.run_dir}' has no checkpoint {ckpt.name}; nothing to load.")
        ctx, algo = self._build()
        state = load_tensors(ckpt)
        algo.load_state_dict(state["algorithm"])
        restore_rng_state(state["rng"], ctx.np_rng, ctx.torch_gen)
        return ctx, algo


def keep_fractions(value: Any) -> list[float]:
    """Validate ``keep_checkpoints``: progress fractions in (0, 1] at which a checkpoint is kept."""
    if value is None:
        return []
    try:
        fractions = sorted(float(f) for f in value)
        valid = all(0.0 < f <= 1.0 for f in fractions)
    except (TypeError, ValueError):
        valid = False
    if not valid:
        raise ConfigError(
            f"keep_checkpoints={value} is not valid: give a list of fractions of the budget in (0, 1], "
            "e.g. keep_checkpoints=[0.25,0.5,0.75,1.0], or [] for none."
        )
    return fractions


def load_run_config(run_dir: Path) -> DictConfig:
    """Read a run directory's ``config.yaml``, with a clear error if it is not a run directory."""
    path = Path(run_dir) / "config.yaml"
    if not path.exists():
        raise CooptError(f"'{run_dir}' is not a coopt run directory: it has no config.yaml.")
    cfg = OmegaConf.load(path)
    assert isinstance(cfg, DictConfig)
    return cfg


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    """``summary.json`` of a run, or None for an unfinished one."""
    path = Path(run_dir) / "summary.json"
    return json.loads(path.read_text()) if path.exists() else None


__all__ = ["Run", "build_context", "load_run_config", "read_metrics", "read_summary"]
