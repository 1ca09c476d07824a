"""The ``coopt`` command line: ``run``, ``list``, ``resume``, ``eval``, ``report``, ``compare``.

``coopt run`` is Hydra: the dispatcher validates component names (with "Did you mean ...?"), fills
in the components a space or simulator asks for by default, rewrites ``sys.argv`` and calls the
``hydra.main`` function, so multirun, ``--help``, ``--cfg`` and ``--info`` keep working. Before Hydra
makes a run directory, the run-level settings are checked and a directory that already holds a run is
refused (:func:`check_before_start`). During a run, what the terminal shows is also written to the
run's ``coopt.log`` (:func:`run_log`); Ctrl-C ends it with one line and exit code 130, SIGTERM
(a scheduler's stop) the same way with 143.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import re
import shutil
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf, open_dict

from coopt_core import completion, hydra_support
from coopt_core.algorithm import RunResult
from coopt_core.errors import CooptError, unknown_name
from coopt_core.hookspecs import COMPONENT_LABELS
from coopt_core.registry import get_registry
from coopt_core.resolution import GROUP_ORDER, check_setting_keys, resolve_components
from coopt_core.run_files import check_output_dirs
from coopt_core.run_lock import LOCK_FILE, check_not_in_use, run_lock

HYDRA_VALUE_FLAGS = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
                     "--config-dir", "-cd", "--experimental-rerun", *completion.FLAGS}
HYDRA_INFO_VALUES = {"all", "config", "defaults", "defaults-tree", "plugins", "searchpath"}

hydra_support.register_resolvers()


class _State:
    task_started = False
    multirun = False
    failures: list[str] = []


# -- run -------------------------------------------------------------------------------------
def _split_hydra_args(args: Sequence[str]) -> tuple[list[str], list[str]]:
    flags: list[str] = []
    overrides: list[str] = []
    it = iter(range(len(args)))
    skip = False
    for i in it:
        if skip:
            skip = False
            continue
        arg = args[i]
        if arg.startswith("-") and "=" not in arg.split("-", 2)[-1][:1]:
            flags.append(arg)
            nxt = args[i + 1] if i + 1 < len(args) else None
            if nxt is not None and (arg in HYDRA_VALUE_FLAGS or (arg in ("--info", "-i") and nxt in HYDRA_INFO_VALUES)):
                flags.append(nxt)
                skip = True
        else:
            overrides.append(arg)
    return flags, overrides


def cfg_launcher(hydra_cfg: Any) -> DictConfig:
    """The launcher node of Hydra's config (typed loosely by Hydra)."""
    node = hydra_cfg.launcher
    return node if isinstance(node, DictConfig) else OmegaConf.create(dict(node))


@hydra.main(version_base="1.3", config_path="pkg://coopt_conf", config_name="config")
def _hydra_entry(cfg: DictConfig) -> None:
    _State.task_started = True
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    from hydra.types import RunMode

    from coopt_core.runner import check_run_settings, clear_run, existing_run_error, holds_run
    from coopt_core.threads import available_cores

    if hydra_cfg.mode == RunMode.MULTIRUN and cfg.get("threads") is None:
        # Parallel sweep jobs share the cores: one job's torch must not take them all.
        jobs = int(OmegaConf.select(cfg_launcher(hydra_cfg), "n_jobs", default=1) or 1)
        with open_dict(cfg):
            cfg.threads = max(1, available_cores() // max(1, jobs))
    log = run_dir / "coopt.log"
    log_size = log.stat().st_size if log.exists() else 0
    with contextlib.ExitStack() as held:
        try:  # again here: a sweep's jobs, and a directory named by an interpolation Hydra resolved later
            check_run_settings(cfg)
            held.enter_context(run_lock(run_dir))  # until the run ends: another process may be writing there
            if holds_run(run_dir):
                if not cfg.get("overwrite", False):
                    raise existing_run_error(run_dir)
                clear_run(run_dir)  # before the log of the new run starts
        except CooptError as exc:
            _report_failure(run_dir, str(exc), log_size)
            return
        typed = OmegaConf.to_container(hydra_cfg.overrides.task)  # as typed: ${...} stays unresolved
        command = "coopt run " + " ".join(str(o) for o in (typed if isinstance(typed, list) else []))
        code, message = execute_logged(cfg, run_dir, command, resume=False,
                                       label=str(run_dir) if _State.multirun else "")
    if code in (130, 143):  # Ctrl-C, SIGTERM: the run has printed how far it got
        sys.exit(code)
    if code != 0:
        _report_failure(run_dir, message, log_size, printed=True)


def _report_failure(run_dir: Path, message: str, log_size: int, printed: bool = False) -> None:
    """A run that failed to start or stopped with a user error: a sweep goes on (and exits with 2 at the
    end); a single run exits with 2 and leaves no empty run directory behind."""
    if _State.multirun:
        _State.failures.append(f"{run_dir}: {message}")
        if not printed:
            print(f"coopt: error in {run_dir}: {message}", file=sys.stderr)
        return
    if not printed:
        print(f"coopt: error: {message}", file=sys.stderr)
    _discard_if_empty(run_dir, log_size)
    sys.exit(2)


def _discard_if_empty(run_dir: Path, log_size: int = 0) -> None:
    """Remove a run directory a failed start left with nothing but Hydra's files and a log that this
    start alone wrote (``log_size``: the log's size before it; a mistyped setting should not leave an
    empty run behind); anything else there is kept."""
    entries = {p.name for p in run_dir.iterdir()} if run_dir.is_dir() else {"?"}
    if entries <= {".hydra", "coopt.log", LOCK_FILE} and log_size == 0:
        shutil.rmtree(run_dir, ignore_errors=True)
        day = run_dir.parent  # the default layout's runs/<date>/, if that run was its only one
        if re.fullmatch(r"\d{4}-\d{2}-\d{2}", day.name) and day.is_dir() and not any(day.iterdir()):
            day.rmdir()


class _Tee:
    """A terminal stream whose text also goes to the run's log; progress-bar redraws (``\\r``) stay
    off the log. Everything else (``isatty``, ``fileno``, ...) is the terminal stream's."""

    def __init__(self, stream: TextIO, log: TextIO) -> None:
        self._stream, self._log = stream, log
        self._redrawing = False

    def write(self, text: str) -> int:
        n = self._stream.write(text)
        if "\r" in text:
            self._redrawing = True
        elif self._redrawing and not text.strip():
            self._redrawing = False  # the line break that ends a progress bar
        else:
            self._redrawing = False
            self._log.write(text)
            self._log.flush()
        return n

    def flush(self) -> None:
        self._stream.flush()
        self._log.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextlib.contextmanager
def run_log(run_dir: Path, command: str = "") -> Iterator[None]:
    """Also write what goes to the terminal (stdout, stderr) and Python's warnings to ``run_dir/coopt.log``.

    The log is appended to, so a resumed run's output follows the first part's; ``command`` starts
    each part with a line naming it and the time. Warnings are logged where they are shown, so also
    where something else (a test runner) collects them instead of printing them.
    """
    with open(Path(run_dir) / "coopt.log", "a", encoding="utf-8", errors="replace") as log:
        if command:
            log.write(f"[coopt] {command} ({datetime.datetime.now():%Y-%m-%d %H:%M:%S})\n")
            log.flush()
        out, err, show = sys.stdout, sys.stderr, warnings.showwarning

        def showwarning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                        file: TextIO | None = None, line: str | None = None) -> None:
            log.write(warnings.formatwarning(message, category, filename, lineno, line))
            log.flush()
            show(message, category, filename, lineno, err if file is None else file, line)  # not logged twice

        sys.stdout, sys.stderr = _Tee(out, log), _Tee(err, log)  # type: ignore[assignment]
        warnings.showwarning = showwarning
        try:
            yield
        finally:
            sys.stdout, sys.stderr, warnings.showwarning = out, err, show


def execute_logged(cfg: DictConfig, run_dir: Path, command: str, resume: bool, label: str = "") -> tuple[int, str]:
    """Run (or resume) with the terminal's output also in ``coopt.log``, and report how it ended.

    Args:
        cfg: The run config.
        run_dir: The run directory.
        command: The command line, for the log.
        resume: Continue from the last checkpoint.
        label: Put in error messages (a sweep job's directory).

    Returns:
        ``(exit code, message)``: 0 when finished; 2 and the error after a user error; 130 (143) and
        the one line it printed after Ctrl-C (SIGTERM).
    """
    from coopt_core.runner import Run, RunInterrupted

    check_not_in_use(run_dir)  # before the log: it belongs to the process running there
    with run_log(run_dir, command):
        try:
            result = Run(cfg, run_dir).execute(resume=resume)
        except CooptError as exc:
            print(f"coopt: error{' in ' + label if label else ''}: {exc}", file=sys.stderr)
            return exc.exit_code, str(exc)
        except RunInterrupted as exc:
            print(f"coopt: {exc}", file=sys.stderr)
            return exc.exit_code, str(exc)
        assert result is not None
        print_result(run_dir, result)
        if resume:
            _note_stale_evaluations(run_dir)
    return 0, ""


def _note_stale_evaluations(run_dir: Path) -> None:
    """Name the ``coopt eval`` files of a resumed run that evaluated a checkpoint before its end."""
    stale = []
    for path in sorted(run_dir.glob("eval*.json")):
        try:
            progress = json.loads(path.read_text()).get("progress") or {}
        except (OSError, ValueError, AttributeError):
            continue
        if isinstance(progress, dict) and progress.get("finished") is False:
            stale.append(path.name)
    if stale:
        print(f"[coopt]   made before the run finished (run 'coopt eval' again): {', '.join(stale)}")


def check_before_start(overrides: list[str], multirun: bool) -> None:
    """Refuse a run before Hydra makes its directory: a run-level setting out of range, or a run
    directory (a sweep directory) that already holds a run without ``overwrite=true``. (Whether the
    directory can be made at all is :func:`~coopt_core.run_files.check_output_dirs`'s check.)

    What does not parse or compose here is left to Hydra, which says why; the run checks again.

    Raises:
        ConfigError: A run-level setting out of range, naming the key and its valid range.
        CooptError: The run (sweep) directory holds a run, with the ways out.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from coopt_core.runner import (
        RUN_SETTINGS,
        check_run_setting,
        check_run_settings,
        existing_run_error,
        holds_run,
        run_progress,
    )

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except Exception:  # noqa: BLE001 - Hydra reports what does not parse
        return
    typed = {o.key_or_group for o in parsed}
    fixed: list[str] = []
    swept: set[str] = set()
    for override, text in zip(parsed, overrides):
        if not override.is_sweep_override():
            fixed.append(text)
            continue
        swept.add(override.key_or_group)
        if override.key_or_group in RUN_SETTINGS:
            try:
                values = list(override.sweep_iterator())
            except Exception:  # noqa: BLE001 - a sweep Hydra's sweeper expands (and reports) itself
                continue
            for value in values:
                if not (isinstance(value, str) and "${" in value):
                    check_run_setting(override.key_or_group, value, "in the sweep on the command line")
    try:
        GlobalHydra.instance().clear()
        with initialize_config_module(config_module="coopt_conf", version_base="1.3"):
            cfg = compose(config_name="config", overrides=fixed, return_hydra_config=True)
    except Exception:  # noqa: BLE001 - Hydra reports what does not compose
        return
    check_run_settings(cfg, lambda key: "on the command line" if key in typed else "in conf/config.yaml")
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    try:
        target = Path(str(OmegaConf.select(cfg, key)))
    except Exception:  # noqa: BLE001 - a directory that only resolves inside Hydra's job
        return
    if not multirun:
        check_not_in_use(target)  # before Hydra writes its files there
    elif target.is_dir():  # a job of the sweep may be aimed at a run another process is running
        for lock in sorted(target.rglob(LOCK_FILE)):
            check_not_in_use(lock.parent)
    if "overwrite" in swept or cfg.get("overwrite", False):
        return
    if not multirun:
        if holds_run(target):
            raise existing_run_error(target)
        return
    if not target.is_dir():
        return
    runs = sorted({p.parent for name in ("summary.json", "metrics.jsonl") for p in target.rglob(name)}
                  | {p.parent.parent for p in target.rglob("checkpoints/state.pt")})
    runs = [r for r in runs if holds_run(r)]
    if runs:
        shown = ", ".join(str(r) for r in runs[:3]) + (f" and {len(runs) - 3} more" if len(runs) > 3 else "")
        unfinished = [r for r in runs if run_progress(r) is not None]
        resume = (f"To continue an unfinished one: coopt resume {unfinished[0]}." if unfinished
                  else "They are finished.")
        raise CooptError(
            f"The sweep directory '{target}' already holds {len(runs)} run(s) ({shown}); a new sweep there would "
            f"overwrite them, so nothing was written. {resume} To start a new sweep, choose another directory "
            "(hydra.sweep.dir=..., or leave hydra.sweep.dir out for a new one under multirun/); to replace "
            "those runs and delete their files, add overwrite=true."
        )


def print_result(run_dir: Path, result: RunResult) -> None:
    """The final summary of a run on the terminal."""
    from coopt_core.runner import read_summary

    summary = read_summary(run_dir) or {}
    design = summary.get("best_design")
    text = str(design)
    if len(text) > 160:
        text = text[:157] + "..."
    print(f"\n[coopt] run finished in {summary.get('wall_time_s', float('nan')):.1f} s")
    print(f"[coopt]   {result.score_name}: {result.best_score:.6g}")
    for key, value in (summary.get("metrics") or {}).items():
        print(f"[coopt]   {key}: {value}")
    unstable = _unstable_line(summary.get("unstable_episodes"))
    if unstable:
        print(f"[coopt]   {unstable}")
    print(f"[coopt]   best design: {text}")
    plots = sorted(p.name for p in (run_dir / "plots").glob("*.png")) if (run_dir / "plots").exists() else []
    if plots:
        print(f"[coopt]   plots: {', '.join(plots)}")
    print(f"[coopt]   run directory: {run_dir}")


def _unstable_line(unstable: Any) -> str | None:
    """The summary's ``unstable_episodes`` in words; None where no episode was unstable."""
    if not isinstance(unstable, dict) or not unstable.get("count"):
        return None
    count, episodes = int(unstable["count"]), unstable.get("episodes")
    if not episodes:
        return f"unstable episodes: {count:,} (the simulation diverged; see coopt.log)"
    if count >= episodes:
        return (f"unstable episodes: all {episodes:,}: the simulation diverged in every episode, so the scores "
                "say nothing about the designs (see coopt.log)")
    return f"unstable episodes: {count:,} of {episodes:,} ({count / episodes:.1%}; the simulation diverged)"


def cmd_run(args: list[str]) -> int:
    """``coopt run [+space=X +sim=Y ...]``."""
    flags, overrides = _split_hydra_args(args)
    if any(f in completion.FLAGS for f in flags):
        return cmd_shell_completion([v for f, v in zip(flags, flags[1:]) if f in completion.FLAGS])
    registry = get_registry()
    hydra_support.install(registry)
    informational = any(f in ("--help", "-h", "--hydra-help", "--info", "-i", "--cfg", "-c", "--version")
                        for f in flags)
    multirun = any(f in ("-m", "--multirun") for f in flags)
    if not (informational and not overrides):
        overrides = resolve_components(overrides, registry)
        check_setting_keys(overrides)
        if not informational:
            check_output_dirs(overrides)
            check_before_start(overrides, multirun)
    _State.multirun = multirun
    _State.task_started = False
    _State.failures = []
    sys.argv = ["coopt run", *flags, *overrides]
    try:
        _hydra_entry()
    except SystemExit as exc:
        if exc.code in (130, 143):
            return int(exc.code)  # Ctrl-C, SIGTERM: the run has printed how far it got
        if exc.code not in (0, None) and (exc.code == 2 or not _State.task_started):
            return 2  # a CooptError in the run, or Hydra has printed why the config does not compose
        raise
    return 2 if _State.failures else 0


def cmd_shell_completion(args: list[str]) -> int:
    """``coopt [run] -sc install=SHELL``: Hydra's completion script for ``coopt`` (bash, zsh, fish);
    ``coopt -sc query=SHELL``, which that script runs: the completions of the line in ``COMP_LINE``
    (:mod:`coopt_core.completion`)."""
    request = completion.parse_request(args)
    if request.action != "query":
        return _hydra_shell_completion(args)
    line = completion.typed_line()
    with completion.quiet():
        if line.command != "run":
            print(completion.format_choices(completion.complete_words(line, COMMANDS, get_registry), request.shell))
            return 0
        registry = get_registry()
        hydra_support.install(registry)
        flags, overrides = _split_hydra_args(line.words)
        os.environ["COMP_LINE"] = completion.hydra_line(flags, overrides, line.word, registry)
        return _hydra_shell_completion(args)


def _hydra_shell_completion(args: list[str]) -> int:
    """Hydra's ``-sc`` for the program ``coopt``, the name its completion script registers and calls."""
    sys.argv = ["coopt", "-sc", *args]
    try:
        _hydra_entry()
    except SystemExit as exc:  # Hydra has printed why
        return exc.code if isinstance(exc.code, int) else 1
    return 0


# -- other commands --------------------------------------------------------------------------
def cmd_list(args: list[str]) -> int:
    """``coopt list``: every registered component, its plugin and a description."""
    argparse.ArgumentParser(prog="coopt list", description="List registered components.").parse_args(args)
    registry = get_registry()
    sections = [(f"{COMPONENT_LABELS[group]}s (+{group}=NAME):", group) for group in GROUP_ORDER]
    for title, group in [*sections, ("run loggers (loggers=[NAME,...]):", "logger")]:
        table = registry.components[group]
        print(title)
        if not table:
            print("  (none installed)")
        width = max((len(n) for n in table), default=0)
        pwidth = max((len(c.plugin) for c in table.values()), default=0)
        for name in sorted(table):
            c = table[name]
            extra = ""
            if group == "space" and c.kind:
                extra = f" [{c.kind}]"
            elif c.accepts:
                extra = f" [accepts: {', '.join(c.accepts)}]"
            print(f"  {name:<{width}}  {c.plugin:<{pwidth}}  {c.description}{extra}")
        print()
    if registry.broken:
        print("plugins that failed to load:")
        for b in registry.broken:
            print(f"  {b.name}: {b.reason}")
    if registry.disabled:
        print(f"disabled by COOPT_DISABLE_PLUGINS: {', '.join(sorted(registry.disabled))}")
    return 0


def cmd_info(args: list[str]) -> int:
    """``coopt info TYPE NAME``: a component's plugin, config and (for spaces) size and default design."""
    from omegaconf import OmegaConf

    from coopt_core.config import compose_component

    parser = argparse.ArgumentParser(prog="coopt info", description="Describe one registered component.")
    parser.add_argument("type", help=f"component type: {', '.join(GROUP_ORDER)}")
    parser.add_argument("name", help="registered name (see 'coopt list')")
    ns = parser.parse_args(args)
    registry = get_registry()
    comp = registry.get(ns.type, ns.name)
    node = compose_component(registry, ns.type, ns.name)
    print(f"{COMPONENT_LABELS[ns.type]} '{comp.name}' from plugin '{comp.plugin}': {comp.description}")
    for label, is_setting in (("default components", False), ("their settings", True)):
        items = [f"{k}={v}" for k, v in comp.defaults.items() if ("." in k) == is_setting]
        if items:
            print(f"{label}: " + ", ".join(items))
    print("config (override as " + f"{ns.type}.KEY=VALUE):")
    print("  " + OmegaConf.to_yaml(node).strip().replace("\n", "\n  "))
    if ns.type == "space":
        space = registry.create_from_config("space", node)
        size = space.size()
        print(f"kind: {space.kind}")
        print(f"size: {size:,} designs" if size is not None else "size: infinite (continuous)")
        print(f"design features: {space.feature_dim}")
        print(f"summary: {space.describe()}")
        text = json.dumps(space.to_json(space.default()))
        print(f"default design: {text if len(text) < 400 else text[:397] + '...'}")
    elif ns.type == "sim":
        print(f"accepts design kinds: {', '.join(comp.accepts) or '(none)'}")
        compatible = [n for n, c in registry.components["space"].items() if c.kind in comp.accepts]
        print(f"spaces it can simulate: {', '.join(sorted(compatible)) or '(none installed)'}")
    return 0


def _run_dir_arg(
    prog: str, args: list[str], help_text: str, configure: Callable[[argparse.ArgumentParser], None] | None = None
) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=prog, description=help_text)
    parser.add_argument("run_dir", type=Path, help="a run directory (holds config.yaml)")
    if configure is not None:
        configure(parser)
    ns = parser.parse_args(args)
    if not ns.run_dir.is_dir():
        raise CooptError(f"Run directory '{ns.run_dir}' does not exist.")
    return ns


def cmd_resume(args: list[str]) -> int:
    """``coopt resume RUN_DIR``: continue a killed run from its last checkpoint."""
    from coopt_core.runner import check_run_settings, load_run_config

    ns = _run_dir_arg("coopt resume", args, "Continue a run from its last checkpoint.")
    get_registry().warn_broken()
    hydra_support.register_resolvers()
    cfg = load_run_config(ns.run_dir)
    check_run_settings(cfg, f"in {ns.run_dir / 'config.yaml'}")
    code, _ = execute_logged(cfg, ns.run_dir, f"coopt resume {ns.run_dir}", resume=True)
    return code


def cmd_eval(args: list[str]) -> int:
    """``coopt eval RUN_DIR [GROUP.KEY=VALUE ...]``: re-evaluate the final design and controller,
    optionally under changed simulator or task settings (transfer evaluation).

    An unfinished run (killed, not yet resumed) is evaluated at its last checkpoint, with a warning that
    names its progress; every eval file records the progress of the checkpoint it evaluated.
    """
    from coopt_core.checkpoint import write_json
    from coopt_core.eval_overrides import apply_eval_overrides, checkpoint_progress
    from coopt_core.runner import Run, load_run_config

    def options(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("overrides", nargs="*", metavar="GROUP.KEY=VALUE",
                            help="evaluate under changed simulator or task settings, e.g. sim.mode=full "
                                 "(existing sim.* and task.* keys only; config.yaml is not changed)")
        parser.add_argument("--episodes", type=int, default=None,
                            help="episodes to average over (default: the algorithm's eval_episodes)")
        parser.add_argument("--seed", type=int, default=None,
                            help="seed of the evaluation episodes (default: the run's seed, which repeats "
                                 "its final evaluation; a fresh one removes the selection bias of best-of-N)")

    ns = _run_dir_arg("coopt eval", args, "Re-evaluate a run's final design and controller.", options)
    cfg, tag = apply_eval_overrides(load_run_config(ns.run_dir), ns.overrides)
    ctx, algo = Run(cfg, ns.run_dir).load_finished()
    progress = checkpoint_progress(algo)
    if not progress["finished"]:
        print(f"coopt: warning: '{ns.run_dir}' is unfinished ({progress['done']:,} of {progress['total']:,} "
              f"{progress['unit']}; resume it first: coopt resume {ns.run_dir}); this evaluates its last "
              "checkpoint, not the final design and controller.", file=sys.stderr)
    out = algo.evaluate(ctx, episodes=ns.episodes, seed=ns.seed)
    if ns.overrides:
        out = {**out, "overrides": list(ns.overrides)}
    out = {**out, "progress": progress}
    name = "eval" + ("" if ns.seed is None else f"_seed{ns.seed}") + (
        "" if ns.episodes is None else f"_episodes{ns.episodes}") + tag
    write_json(ns.run_dir / f"{name}.json", out)
    for key, value in out.items():
        print(f"{key}: {value}")
    print(f"written: {ns.run_dir / f'{name}.json'}")
    return 0


def cmd_report(args: list[str]) -> int:
    """``coopt report RUN_DIR``: redraw a run's plots and write its self-contained ``report.html``."""
    from coopt_core.report_html import write_run_report
    from coopt_core.runner import Run, load_run_config, read_summary

    ns = _run_dir_arg("coopt report", args, "Redraw a run's plots from its files and write report.html.")
    run = Run(load_run_config(ns.run_dir), ns.run_dir)
    summary = read_summary(ns.run_dir)
    if summary is not None:
        ctx, algo = run.load_finished()
        result = RunResult(ctx.space.from_json(summary["best_design"]), float(summary["best_score"]),
                           summary.get("score_name", "return"))
        algo.write_artifacts(ctx, result)
        drawn = run.report(algo.progress_unit, algo.plotted_metrics)
    else:
        drawn = run.report()
    for path in sorted((ns.run_dir / "plots").glob("*")) if (ns.run_dir / "plots").exists() else drawn:
        print(path)
    print(write_run_report(ns.run_dir))
    return 0


def cmd_compare(args: list[str]) -> int:
    """``coopt compare DIR...``: one table (CSV, markdown), a plot and ``report.html`` over runs or sweeps."""
    from coopt_core.compare import compare
    from coopt_core.report_html import write_compare_report

    parser = argparse.ArgumentParser(prog="coopt compare", description="Aggregate runs into a table and a plot.")
    parser.add_argument("dirs", nargs="+", type=Path, help="run directories or sweep directories")
    parser.add_argument("--out", type=Path, default=None, help="where to write compare.csv/.md/.png, report.html")
    ns = parser.parse_args(args)
    table = compare(ns.dirs, ns.out)
    print(table)
    print(write_compare_report(ns.dirs, ns.out))
    return 0


def cmd_bench(args: list[str]) -> int:
    """``coopt bench SUITE``: a benchmark suite of spaces x methods x seeds (:mod:`coopt_core.bench`)."""
    from coopt_core.bench.command import cmd_bench as bench

    return bench(args)


COMMANDS: dict[str, Callable[[list[str]], int]] = {
    "run": cmd_run,
    "list": cmd_list,
    "info": cmd_info,
    "resume": cmd_resume,
    "eval": cmd_eval,
    "report": cmd_report,
    "compare": cmd_compare,
    "bench": cmd_bench,
}

USAGE = """usage: coopt COMMAND [ARGS]

Co-optimization of robot design and control.

commands:
  run [+space=X +sim=Y ...]   run an experiment (Hydra overrides; -m for sweeps); no arguments:
                              the default experiment (beacon placement on a built-in floor plan)
  list                        registered design spaces, simulators, tasks, algorithms, ...
  info TYPE NAME              one component: plugin, config, and a space's size and default design
  resume RUN_DIR              continue a killed run from its last checkpoint
  eval RUN_DIR [--seed S] [sim.KEY=V ...]
                              re-evaluate a run's final design and controller, optionally under
                              changed simulator or task settings (e.g. sim.mode=full)
  report RUN_DIR              redraw a run's plots; write report.html (opens from disk)
  compare DIR...              aggregate runs or sweeps into a table, a plot and report.html
  bench SUITE [--only ...]    run or continue a benchmark suite; write its leaderboard

shell completion: eval "$(coopt run -sc install=bash)" (zsh: install=zsh, fish: coopt run -sc install=fish | source)

'coopt run --help' shows the config; docs: docs/architecture.md, docs/plugins.md."""


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for user errors, with a one-paragraph message)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0
    cmd, rest = args[0], args[1:]
    try:
        if cmd in completion.FLAGS:
            return cmd_shell_completion(rest)
        if cmd not in COMMANDS:
            raise unknown_name("command", cmd, COMMANDS, "Run 'coopt --help'.")
        return COMMANDS[cmd](rest)
    except CooptError as exc:
        print(f"coopt: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM outside a run's iterations (a run says more itself)
        from coopt_core.runner import Terminated

        print(f"coopt: {exc or ('terminated (SIGTERM).' if isinstance(exc, Terminated) else 'interrupted.')}",
              file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130


def _stop_on_sigterm() -> None:
    """Make SIGTERM stop the command as Ctrl-C does (a one-line message, checkpoints kept), where it is
    not ignored and this is the main thread."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:
        return

    def terminated(signum: int, frame: object) -> None:
        from coopt_core.runner import Terminated

        raise Terminated()

    signal.signal(signal.SIGTERM, terminated)


def console() -> None:
    """The ``coopt`` console script (SIGTERM stops it as Ctrl-C does)."""
    _stop_on_sigterm()
    sys.exit(main())


