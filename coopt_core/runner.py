"""The runner: builds a run's components from its config and drives the algorithm.

Run directory layout::

    config.yaml        resolved config (enough to reproduce or resume the run)
    metrics.jsonl      one record per iteration
    summary.json       best design, score, budget used, wall and CPU time, seed, versions
    checkpoints/       state.pt (tensors, loaded with weights_only) + state.json (progress, RNG-free data),
                       plus kept copies at_<progress>.pt at the fractions of ``keep_checkpoints``
    designs/           best.json, top_k.json, plus simulator-native exports
    plots/             pictures
    coopt.log          what the terminal showed during the run and its resumptions, and the warnings
    tb/                TensorBoard event files (the default run logger, ``loggers=[tensorboard]``)
    mlflow_run.json    the MLflow run of ``loggers=[mlflow]``, continued by a resume
    eval*.json         ``coopt eval`` results, each with the progress of the checkpoint it evaluated
    report.html        written by ``coopt report``: the run on one self-contained page (coopt_core.report_html)

A directory that already holds a run (:func:`holds_run`) is never started over unless the config
says ``overwrite: true``; the run-level settings are checked (:func:`check_run_settings`) before
anything is written. Ctrl-C ends a run with :class:`RunInterrupted`, which names its last checkpoint.
"""

from __future__ import annotations

import importlib.metadata
import json
import platform
import re
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict

from coopt_core import hookspecs, ray_executor
from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.checkpoint import (
    atomic_write_bytes,
    load_run_state,
    load_tensors,
    restore_rng_state,
    rng_state,
    save_tensors,
    to_jsonable,
    write_json,
)
from coopt_core.device import DEVICE_OPTIONS, resolve_device
from coopt_core.errors import ConfigError, CooptError
from coopt_core.loggers import EngineWarnings, RunLoggers, build_loggers
from coopt_core.loggers.engine import write_engine_report
from coopt_core.metrics import MetricsWriter, read_metrics
from coopt_core.plots import plot_metrics, plot_sampled_returns, plot_weighted_returns
from coopt_core.progress import ProgressBar
from coopt_core.registry import Registry, get_registry
from coopt_core.run_context import RunContext
from coopt_core.run_files import read_config, read_json
from coopt_core.run_lock import LOCK_FILE, run_lock
from coopt_core.threads import configure_threads

CHECKPOINT = "checkpoints/state.pt"
REQUIRED_GROUPS = ("space", "sim", "algorithm")
RUN_FILES = ("summary.json", "metrics.jsonl", CHECKPOINT)
"""Files only a started run writes: a directory holding any of them holds a run."""
KEEP_ON_OVERWRITE = (".hydra", "coopt.log", LOCK_FILE)
"""What ``overwrite=true`` leaves in place (Hydra's files of the new run, the log it is writing, and
the lock it holds)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a scheduler stopping or preempting the job, ``kill``), raised in the main thread by the
    handler the ``coopt`` command installs, so that a run stops as it does on Ctrl-C (exit code 143)."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during a run: says how far it got and how to continue (the CLI exits with code
    130 after Ctrl-C, 143 after SIGTERM).

    Args:
        run_dir: The run directory.
        iteration: Iterations completed when the interruption came.
        checkpoint: The iteration of the last checkpoint, or None when there is none.
        finished: Whether the budget was spent (the interruption came while writing the results).
        terminated: Whether SIGTERM stopped it (:class:`Terminated`) rather than Ctrl-C.
    """

    exit_code = 130

    def __init__(self, run_dir: Path, iteration: int, checkpoint: int | None, finished: bool = False,
                 terminated: bool = False) -> None:
        super().__init__(run_dir, iteration, checkpoint, finished)
        self.run_dir, self.iteration, self.checkpoint, self.finished = run_dir, iteration, checkpoint, finished
        self.terminated = terminated
        if terminated:
            self.exit_code = 143

    def __str__(self) -> str:
        how = "terminated (SIGTERM)" if self.terminated else "interrupted"
        if self.finished:
            where = f"{how} while writing the results of {self.iteration} iterations"
        else:
            where = f"{how} at iteration {self.iteration + 1} ({self.iteration} done)"
        saved = ("no checkpoint yet, so a resume starts it over" if self.checkpoint is None
                 else f"last checkpoint at iteration {self.checkpoint}")
        return f"{where}; {saved}; continue with 'coopt resume {self.run_dir}'."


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
    device = resolve_device(cfg.get("device", "cpu"))  # a config from before devices ran on the CPU
    seed = int(cfg.seed)
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    import random

    random.seed(seed)
    return RunContext(cfg, space, sim, task, seed, np.random.default_rng(seed), gen, run_dir, registry, device)


def cpu_seconds() -> float:
    """CPU seconds of this process (every thread) and of its child processes that have ended (a
    sweep's jobs, finished worker processes); live worker processes count once they end."""
    try:
        import resource
    except ImportError:  # not on POSIX: this process only
        return time.process_time()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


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
        algo = ctx.make("algorithm")  # like every component: one that takes a device inherits the run's
        algo.setup(ctx)
        return ctx, algo

    def execute(self, resume: bool = False, max_iterations: int | None = None) -> RunResult | None:
        """Run to the end of the budget (or ``max_iterations`` more iterations, for tests).

        A fresh run refuses a directory that already holds one (:func:`holds_run`) unless the config
        says ``overwrite: true``, which deletes that run's files first.

        Returns:
            The result, or None when stopped early by ``max_iterations``.

        Raises:
            ConfigError: A run-level setting out of range (before anything is written).
            CooptError: A fresh run in a directory that already holds one.
            RunInterrupted: Ctrl-C; the run can be resumed from its last checkpoint.
        """
        check_run_settings(self.cfg)
        keep = keep_fractions(self.cfg.get("keep_checkpoints"))
        loggers = build_loggers(self.cfg.get("loggers"), self.registry)  # checked before anything is written
        self.run_dir.mkdir(parents=True, exist_ok=True)
        with run_lock(self.run_dir):  # before the files are looked at: another process may be writing them
            if not resume:
                if holds_run(self.run_dir) and not self.cfg.get("overwrite", False):
                    raise existing_run_error(self.run_dir)
                clear_run(self.run_dir)
            return self._execute(resume, max_iterations, keep, loggers)

    def _execute(self, resume: bool, max_iterations: int | None, keep: list[float], loggers: RunLoggers,
                 ) -> RunResult | None:
        iteration, checkpoint, finished, summarized = 0, None, False, False
        engine = EngineWarnings().start()
        try:
            ctx, algo = self._build()
            wall, cpu = 0.0, 0.0
            writer = MetricsWriter(self.run_dir / "metrics.jsonl")
            ckpt = self.run_dir / CHECKPOINT
            if resume and ckpt.exists():
                state = load_run_state(ckpt)
                algo.load_state_dict(state["algorithm"])
                restore_rng_state(state["rng"], ctx.np_rng, ctx.torch_gen)
                iteration, wall = int(state["iteration"]), float(state["wall_time"])
                cpu = float(state.get("cpu_time", 0.0))  # absent in checkpoints written before it was kept
                checkpoint = iteration
                writer.truncate(iteration)
            else:
                if (self.run_dir / "metrics.jsonl").exists():
                    (self.run_dir / "metrics.jsonl").unlink()
                atomic_write_bytes(self.run_dir / "config.yaml", OmegaConf.to_yaml(self.cfg, resolve=True).encode())
            config = OmegaConf.to_container(self.cfg, resolve=True)
            loggers.start(self.run_dir, config, None if checkpoint is None else algo.progress()[0])  # type: ignore[arg-type]
            bar = ProgressBar(algo, enabled=bool(self.cfg.get("progress", True)) and sys.stderr.isatty())
            every = int(self.cfg.get("checkpoint_every", 1))
            done_here = 0
            start, cpu_start = time.perf_counter() - wall, cpu_seconds() - cpu
            try:
                while not algo.finished:
                    if max_iterations is not None and done_here >= max_iterations:
                        return None
                    metrics = algo.step(ctx)
                    iteration += 1
                    done_here += 1
                    done, total = algo.progress()
                    record = {"iteration": iteration, "progress": done, "wall_time": time.perf_counter() - start}
                    record = to_jsonable({**record, **metrics})
                    writer.write(record)
                    loggers.log_iteration(record)
                    bar.update(metrics)
                    self._report_engine_warnings(engine, f"iteration {iteration}")
                    due_keeps = [f for f in keep if done >= f * total and not self._kept(f).exists()]
                    if iteration % every == 0 or algo.finished or due_keeps:
                        self._checkpoint(ctx, algo, iteration, time.perf_counter() - start, cpu_seconds() - cpu_start)
                        checkpoint = iteration
                    for fraction in due_keeps:
                        save_tensors(self._kept(fraction), load_tensors(self.run_dir / CHECKPOINT))
            finally:
                bar.close()
                ray_executor.shutdown()  # a local Ray started for this run; a cluster keeps running
            finished = True
            result = algo.result(ctx)
            self._report_engine_warnings(engine, "the final evaluation")
            summary = self._finish(ctx, algo, result, iteration, time.perf_counter() - start,
                                   cpu_seconds() - cpu_start)
            loggers.log_summary(summary, algo.progress()[0])
            summarized = True
        except KeyboardInterrupt as exc:
            raise RunInterrupted(self.run_dir, iteration, checkpoint, finished, isinstance(exc, Terminated)) from None
        finally:
            loggers.close(finished=summarized)
            engine.stop()
        return result

    def _report_engine_warnings(self, engine: EngineWarnings, when: str) -> None:
        """One counted line per kind of engine warning on the terminal, their texts in ``coopt.log``."""
        tallies = engine.take()
        if tallies:
            from tqdm import tqdm

            write_engine_report(tallies, when, self.run_dir / "coopt.log",
                                lambda line: tqdm.write(line, file=sys.stderr))  # keeps a progress bar whole

    def _kept(self, fraction: float) -> Path:
        return self.run_dir / "checkpoints" / f"at_{fraction:.4g}.pt"

    def kept_checkpoints(self) -> dict[float, Path]:
        """The kept checkpoints of ``keep_checkpoints`` that exist, by progress fraction."""
        found = {f: self._kept(f) for f in keep_fractions(self.cfg.get("keep_checkpoints"))}
        return {f: p for f, p in found.items() if p.exists()}

    def _checkpoint(self, ctx: RunContext, algo: Algorithm, iteration: int, wall: float, cpu: float) -> None:
        save_tensors(
            self.run_dir / CHECKPOINT,
            {"iteration": iteration, "wall_time": wall, "cpu_time": cpu, "algorithm": algo.state_dict(),
             "rng": rng_state(ctx.np_rng, ctx.torch_gen)},
        )
        done, total = algo.progress()
        write_json(self.run_dir / "checkpoints" / "state.json",
                   {"iteration": iteration, "progress": done, "total": total, "unit": algo.progress_unit,
                    "wall_time": wall, "cpu_time": cpu})

    def _finish(self, ctx: RunContext, algo: Algorithm, result: RunResult, iteration: int,
                wall: float, cpu: float) -> dict[str, Any]:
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
            "cpu_time_s": round(cpu, 3),
            **unstable_episodes(self.run_dir / "metrics.jsonl"),
            "exports": [str(p.relative_to(self.run_dir)) for p in exported],
            "versions": package_versions(),
            **to_jsonable(result.extra),
        }
        write_json(self.run_dir / "summary.json", summary)
        algo.write_artifacts(ctx, result)
        self.report(algo.progress_unit, algo.plotted_metrics)
        return summary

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
        state = load_run_state(ckpt)
        algo.load_state_dict(state["algorithm"])
        restore_rng_state(state["rng"], ctx.np_rng, ctx.torch_gen)
        return ctx, algo


def unstable_episodes(metrics: Path) -> dict[str, Any]:
    """``{"unstable_episodes": {"count", "episodes", "fraction"}}``: the episodes that ended because the
    simulation diverged (the records' ``unstable_episodes``) among all that ended (their ``episodes``;
    None where a record lacks it); ``{}`` for an algorithm that does not count unstable episodes."""
    count, episodes, counted, known = 0, 0.0, False, True
    for rec in read_metrics(metrics):
        if _is_number(rec.get("unstable_episodes")):
            count, counted = count + int(rec["unstable_episodes"]), True
            if _is_number(rec.get("episodes")):
                episodes += float(rec["episodes"])
            else:
                known = False
    if not counted:
        return {}
    total = int(episodes) if known else None
    return {"unstable_episodes": {"count": count, "episodes": total,
                                  "fraction": round(count / total, 6) if total else None}}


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


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_number(value: Any) -> bool:
    return _is_int(value) or isinstance(value, (float, np.floating))


def _valid(key: str, value: Any) -> str | None:
    """Why ``value`` is not a valid run-level ``key`` (None where it is, or where ``key`` is not checked)."""
    if key == "seed":
        ok = _is_int(value) and 0 <= int(value) < 2**63
        return None if ok else "a whole number >= 0 (below 2**63), e.g. seed=1; sweep seeds with -m seed=0,1,2"
    if key == "threads":
        ok = value is None or (_is_int(value) and int(value) >= 1)
        return None if ok else "null (the free cores) or a whole number >= 1, e.g. threads=4"
    if key in ("checkpoint_every", "top_k"):
        return None if _is_int(value) and int(value) >= 1 else f"a whole number >= 1, e.g. {key}=5"
    if key == "device":
        if not isinstance(value, str):
            return f"one of {', '.join(DEVICE_OPTIONS)}, e.g. device=cpu"
        resolve_device(value)  # an unknown name, or CUDA where none is visible: its own error says why
        return None
    if key in ("progress", "overwrite", "render"):
        return None if isinstance(value, bool) else f"true or false, e.g. {key}=false"
    if key == "keep_checkpoints":
        try:
            keep_fractions(value)
        except ConfigError:
            return "a list of fractions of the budget in (0, 1], e.g. keep_checkpoints=[0.25,0.5,1.0], or []"
        return None
    if key == "ray.address":
        ok = value is None or (isinstance(value, str) and (value == "auto" or ":" in value))
        return None if ok else "null (a local Ray), 'auto' or 'ray://host:port'"
    if key in ("ray.num_cpus", "ray.rebuild_timeout_s"):
        return None if _is_number(value) and value > 0 else f"a number > 0, e.g. {key}=1.0"
    if key == "ray.replay_limit":
        return None if _is_int(value) and int(value) >= 0 else f"a whole number >= 0, e.g. {key}=100000"
    if key == "ray.channel":
        return None if value in ("auto", "direct", "actor") else "one of auto, direct, actor, e.g. ray.channel=actor"
    return None


RUN_SETTINGS = ("seed", "device", "threads", "checkpoint_every", "keep_checkpoints", "top_k", "progress", "overwrite",
                "render", "ray.address", "ray.num_cpus", "ray.replay_limit", "ray.rebuild_timeout_s", "ray.channel")
"""The run-level keys of ``conf/config.yaml`` that :func:`check_run_settings` checks."""


def check_run_setting(key: str, value: Any, where: str = "") -> None:
    """Refuse one value of a run-level key (see :data:`RUN_SETTINGS`).

    Args:
        key: The key, e.g. ``"seed"`` or ``"ray.num_cpus"``.
        value: Its value, typed as the config holds it (``seed=abc`` gives the string ``"abc"``).
        where: Where the value comes from, e.g. ``"in runs/x/config.yaml"``; default: the command line.

    Raises:
        ConfigError: Naming the key, the value, its type and the valid range.
    """
    valid = _valid(key, value)
    if valid is None:
        return
    if isinstance(value, (DictConfig, ListConfig)):
        value = OmegaConf.to_container(value, resolve=True)
    origin = where or "(set on the command line or in conf/config.yaml)"
    raise ConfigError(
        f"The run setting {key}={value!r} {origin} is not valid ({type(value).__name__}): {key} must be {valid}. "
        "Nothing was written; correct it and start the run again."
    )


def check_run_settings(cfg: DictConfig, where: str | Callable[[str], str] = "") -> None:
    """Check every run-level key of ``cfg`` (:data:`RUN_SETTINGS`) before a run directory is made.

    Keys the config lacks are left out (a config composed elsewhere, or written by an older coopt).

    Args:
        cfg: A run config.
        where: Where the values come from (see :func:`check_run_setting`), or a function of the key
            that says so for each key.

    Raises:
        ConfigError: For the first key whose value is out of range, naming the key and the valid range.
    """
    for key in RUN_SETTINGS:
        origin = where(key) if callable(where) else where
        try:
            value = OmegaConf.select(cfg, key, default=_ABSENT, throw_on_missing=True)
        except Exception as exc:  # noqa: BLE001 - an interpolation that does not resolve, a missing value
            raise ConfigError(
                f"The run setting '{key}' {origin or 'of the run config'} has no value ({exc}); give it one, "
                f"e.g. {key}=... on the command line."
            ) from None
        if value is not _ABSENT:
            check_run_setting(key, value, origin)


_ABSENT = object()


def holds_run(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a started run: a ``summary.json``, ``metrics.jsonl`` or checkpoint, or a
    ``config.yaml`` next to a non-empty ``checkpoints/``. Hydra's ``.hydra/`` files alone are no run."""
    run_dir = Path(run_dir)
    if any((run_dir / name).exists() for name in RUN_FILES):
        return True
    ckpts = run_dir / "checkpoints"
    return (run_dir / "config.yaml").is_file() and ckpts.is_dir() and any(ckpts.iterdir())


def run_progress(run_dir: Path) -> str | None:
    """How far the unfinished run in ``run_dir`` got, e.g. ``"last checkpoint at iteration 4, 21,600 of
    32,000 env steps"`` (from ``checkpoints/state.json``); None for a finished one (with ``summary.json``)."""
    if (Path(run_dir) / "summary.json").exists():
        return None
    try:
        state = json.loads((Path(run_dir) / "checkpoints" / "state.json").read_text())
        unit = f" {state['unit']}" if state.get("unit") else ""
        return (f"last checkpoint at iteration {int(state['iteration'])}, {int(state['progress']):,} of "
                f"{int(state['total']):,}{unit}")
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return "no checkpoint"


def existing_run_error(run_dir: Path) -> CooptError:
    """The refusal to start a run in a directory that already holds one, with the ways out."""
    progress = run_progress(run_dir)
    elsewhere = ("To start a new run, choose another directory (hydra.run.dir=..., or leave hydra.run.dir out "
                 "for a new one under runs/); to replace that run and delete its files, add overwrite=true.")
    if progress is None:
        return CooptError(
            f"The run directory '{run_dir}' already holds a finished run; a new run there would overwrite its "
            f"results, so nothing was written. {elsewhere} ('coopt resume {run_dir}' continues a run only "
            "where it stopped before its end.)"
        )
    return CooptError(
        f"The run directory '{run_dir}' already holds an unfinished run ({progress}); a new run there would "
        f"overwrite it, so nothing was written. To continue it: coopt resume {run_dir}. {elsewhere}"
    )


def clear_run(run_dir: Path) -> None:
    """Delete what a run left in ``run_dir`` (all but :data:`KEEP_ON_OVERWRITE`; the log is emptied)."""
    import shutil

    run_dir = Path(run_dir)
    if not holds_run(run_dir):
        return
    for entry in run_dir.iterdir():
        if entry.name in KEEP_ON_OVERWRITE:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    log = run_dir / "coopt.log"
    if log.is_file():
        with open(log, "r+") as fh:
            fh.truncate(0)


def load_run_config(run_dir: Path) -> DictConfig:
    """Read a run directory's ``config.yaml``, with a clear error if it is not a run directory or the
    file is damaged (:func:`~coopt_core.run_files.read_config`)."""
    path = Path(run_dir) / "config.yaml"
    if not path.exists():
        raise CooptError(f"'{run_dir}' is not a coopt run directory: it has no config.yaml.")
    return read_config(path)


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    """``summary.json`` of a run, or None for an unfinished one.

    Raises:
        ConfigError: A ``summary.json`` that cannot be read or is not a JSON object (damaged);
            ``coopt resume`` writes it again.
    """
    path = Path(run_dir) / "summary.json"
    if not path.exists():
        return None
    summary = read_json(path)
    if not isinstance(summary, dict):
        raise ConfigError(f"'{path}' is damaged: it holds no object of results. 'coopt resume {run_dir}' writes "
                          "it again from the run's last checkpoint.")
    return summary


__all__ = ["Run", "RunInterrupted", "build_context", "check_run_settings", "holds_run", "load_run_config",
           "read_metrics", "read_summary"]
