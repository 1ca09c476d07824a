"""The runs of a suite: one stable directory per (space, method, seed), started, resumed or skipped.

``OUT/<space>/<method>/seed<N>`` holds each run. A directory with ``summary.json`` is finished and
skipped; one that holds an unfinished run (:func:`~coopt_core.runner.holds_run`) is continued as
``coopt resume`` does; the others are new. The new seeds of one (space, method) are one Hydra multirun
(``coopt run -m ... seed=0,1,2``; methods that are bare algorithms share one, :func:`sweeps`), so any
Hydra launcher runs them (``hydra/launcher=...`` on the command line); its ``multirun.yaml`` goes to
``OUT/.multirun/<space>/``. Each finished run is then evaluated on fresh episodes
(``coopt eval RUN --seed S --episodes N``) unless its file exists.
"""

from __future__ import annotations

import contextlib
import fnmatch
import io
import json
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from coopt_core.bench.suite import Evaluation, Suite
from coopt_core.errors import ConfigError, CooptError, did_you_mean
from coopt_core.registry import Registry

FILTER_KEYS = ("space", "method", "seed")
MULTIRUN_DIR = ".multirun"


@dataclass(frozen=True)
class RunSpec:
    """One planned run.

    Attributes:
        space: The space entry's key.
        method: The method's name.
        seed: The seed.
        overrides: The ``coopt run`` overrides, without the seed and the directories.
        run_dir: Its directory.
        evaluation: Its fresh-episode evaluation, or None.
        equal_budget: Whether its budget must equal its space's other methods'.
        algorithm: Its algorithm (``+algorithm=...`` of ``overrides``).
    """

    space: str
    method: str
    seed: int
    overrides: tuple[str, ...]
    run_dir: Path
    evaluation: Evaluation | None
    equal_budget: bool = True
    algorithm: str = ""

    @property
    def state(self) -> str:
        """``"finished"`` (``summary.json``), ``"unfinished"`` (resumed) or ``"new"``."""
        from coopt_core.runner import holds_run

        if (self.run_dir / "summary.json").exists():
            return "finished"
        return "unfinished" if holds_run(self.run_dir) else "new"

    def command(self) -> str:
        """The ``coopt run`` line of this run alone."""
        return shlex.join(["coopt", "run", *self.overrides, f"seed={self.seed}", f"hydra.run.dir={self.run_dir}"])


def parse_filters(values: list[str]) -> list[dict[str, str]]:
    """``--only space=hopper,method=coopt*`` as ``[{"space": "hopper", "method": "coopt*"}]``.

    Each ``--only`` is a conjunction of ``KEY=GLOB`` (keys ``space``, ``method``, ``seed``); a run is kept
    if it matches any of them.

    Raises:
        ConfigError: A malformed filter or an unknown key.
    """
    out = []
    for value in values:
        terms: dict[str, str] = {}
        for part in value.split(","):
            key, sep, glob = part.partition("=")
            key = key.strip()
            if not sep or not glob.strip():
                raise ConfigError(f"--only {value}: '{part}' is not KEY=VALUE; e.g. --only space=hopper,method=coopt "
                                  f"(keys: {', '.join(FILTER_KEYS)}; values may be globs such as 'coopt*').")
            if key not in FILTER_KEYS:
                raise ConfigError(f"--only {value}: unknown key '{key}'.{did_you_mean(key, FILTER_KEYS)} Valid keys: "
                                  f"{', '.join(FILTER_KEYS)}.")
            terms[key] = glob.strip()
        out.append(terms)
    return out


def _matches(run: RunSpec, terms: dict[str, str]) -> bool:
    values = {"space": run.space, "method": run.method, "seed": str(run.seed)}
    return all(fnmatch.fnmatchcase(values[k], glob) for k, glob in terms.items())


def plan_runs(suite: Suite, out: Path, only: list[dict[str, str]] | None = None,
              extra: tuple[str, ...] = ()) -> list[RunSpec]:
    """Every run of ``suite`` (those that match a filter of ``only``), in the suite's order.

    Args:
        suite: The suite.
        out: The suite's output directory.
        only: Filters from :func:`parse_filters`; None or empty keeps every run.
        extra: Overrides given on the command line, last (they win).

    Raises:
        ConfigError: Filters that keep no run, naming the suite's spaces and methods.
    """
    out = Path(out).absolute()
    runs = []
    for entry in suite.spaces.values():
        for name, space_extra in entry.methods.items():
            method = suite.methods[name]
            overrides = (*entry.run_overrides(), *suite.overrides, *method.run_overrides(), *space_extra, *extra)
            for seed in suite.seeds_of(name):
                runs.append(RunSpec(entry.key, name, seed, tuple(overrides), out / entry.key / name / f"seed{seed}",
                                    entry.evaluation, method.equal_budget, method.algorithm))
    if only:
        runs = [r for r in runs if any(_matches(r, terms) for terms in only)]
        if not runs:
            pairs = sorted({f"space={e.key},method={m}" for e in suite.spaces.values() for m in e.methods})
            raise ConfigError(f"--only keeps none of the suite's runs. Its spaces and methods: {'; '.join(pairs)}.")
    return runs


def check_runs(runs: list[RunSpec], registry: Registry) -> None:
    """Check the overrides of every (space, method) as ``coopt run`` would, before any run starts: the
    component names, the simulator's kinds, the algorithm's required components and every setting's key.

    Raises:
        CooptError: The first group that ``coopt run`` would refuse, named.
    """
    from coopt_core.resolution import check_setting_keys, resolve_components

    for (space, method), group in _groups(runs).items():
        try:
            check_setting_keys(resolve_components(list(group[0].overrides), registry))
        except CooptError as exc:
            raise type(exc)(f"Method '{method}' on space '{space}': {exc}") from None


def _groups(runs: list[RunSpec]) -> dict[tuple[str, str], list[RunSpec]]:
    groups: dict[tuple[str, str], list[RunSpec]] = {}
    for run in runs:
        groups.setdefault((run.space, run.method), []).append(run)
    return groups


def sweeps(runs: list[RunSpec]) -> list[list[RunSpec]]:
    """The new runs as multiruns: one per (space, method) and its new seeds, except that the methods of a
    space that are named after their algorithm and have the same other overrides and the same new seeds
    are one multirun over ``+algorithm=a,b,...``, which the launcher runs side by side (unless they
    set ``algorithm.*`` keys: Hydra composes a multirun's config without its swept groups first, and a
    key of a group that is not there yet cannot be overridden)."""
    batches: dict[tuple[object, ...], list[RunSpec]] = {}
    new = [r for r in runs if r.state == "new"]
    for (space, method), group in _groups(new).items():
        first = group[0]
        seeds = tuple(r.seed for r in group)
        rest = tuple(o for o in first.overrides if o != f"+algorithm={first.algorithm}")
        if method == first.algorithm and not any(o.lstrip("+~").startswith("algorithm.") for o in rest):
            key: tuple[object, ...] = ("algorithms", space, rest, seeds)
        else:
            key = ("method", space, method, seeds)
        batches.setdefault(key, []).extend(group)
    return list(batches.values())


def multirun_args(batch: list[RunSpec], out: Path) -> list[str]:
    """The ``coopt run -m`` arguments of one batch of :func:`sweeps`.

    ``hydra.sweep.subdir`` is each run's absolute directory, so the runs land in their stable
    directories while the sweep's own record goes to ``OUT/.multirun/<space>/<method>`` (``algorithms``
    for a sweep over several).
    """
    first = batch[0]
    algorithms = list(dict.fromkeys(r.algorithm for r in batch))
    seeds = ",".join(str(s) for s in dict.fromkeys(r.seed for r in batch))
    sweep = Path(out).absolute() / MULTIRUN_DIR / first.space
    if len(algorithms) == 1 and len({r.method for r in batch}) == 1:
        overrides, sweep, subdir = list(first.overrides), sweep / first.method, first.run_dir.parent / "seed${seed}"
    else:
        overrides = [f"+algorithm={','.join(algorithms)}" if o == f"+algorithm={first.algorithm}" else o
                     for o in first.overrides]
        sweep, subdir = sweep / "algorithms", first.run_dir.parent.parent / "${algorithm.name}" / "seed${seed}"
    return ["-m", *overrides, f"seed={seeds}", f"hydra.sweep.dir={sweep}", f"hydra.sweep.subdir={subdir}"]


def run_suite(runs: list[RunSpec], out: Path, log: TextIO | None = None) -> tuple[list[str], list[str]]:
    """Resume the unfinished runs, start the new ones and evaluate the finished ones.

    Args:
        runs: The planned runs.
        out: The suite's output directory.
        log: Where progress lines go (default: stdout).

    Returns:
        ``(failures, warnings)``: a line for each run that failed (it is left as it is, and the next
        invocation continues it), and for each finished run that could not be evaluated on fresh
        episodes (an algorithm that does not evaluate in episodes: give its space ``evaluation: null``).

    Raises:
        KeyboardInterrupt: Ctrl-C, or :class:`~coopt_core.runner.Terminated` after SIGTERM (the runs keep
            their checkpoints).
    """
    from coopt_core import cli

    stream = log or sys.stdout
    failures: list[str] = []
    warnings: list[str] = []
    for run in runs:
        if run.state == "unfinished":
            print(f"[bench] resuming {run.space}/{run.method}/seed{run.seed}", file=stream, flush=True)
            code = cli.cmd_resume([str(run.run_dir)])
            _stop_on_interrupt(code)
            if code != 0:
                failures.append(f"{run.run_dir}: 'coopt resume' exited with {code}")
    for new in sweeps(runs):
        methods = ",".join(dict.fromkeys(r.method for r in new))
        print(f"[bench] {new[0].space}/{methods}: {len(new)} new run(s), seeds "
              f"{sorted({r.seed for r in new})}", file=stream, flush=True)
        code = cli.cmd_run(multirun_args(new, out))
        _stop_on_interrupt(code)
        failures += [f"{r.run_dir}: the run did not finish (see {r.run_dir / 'coopt.log'})"
                     for r in new if r.state != "finished"]
    for run in runs:
        if run.state == "finished" and run.evaluation is not None:
            problem = evaluate(run, run.evaluation)
            if problem:
                warnings.append(problem)
    return failures, warnings


def _stop_on_interrupt(code: int) -> None:
    from coopt_core.runner import Terminated

    again = "run 'coopt bench' again to continue where it stopped."
    if code == 130:
        raise KeyboardInterrupt(f"interrupted; {again}")
    if code == 143:
        raise Terminated(f"terminated (SIGTERM); {again}")


def evaluate(run: RunSpec, evaluation: Evaluation) -> str | None:
    """Write ``run``'s fresh-episode evaluation unless its file holds one of the finished run.

    Returns:
        None, or why it could not be evaluated (an algorithm that does not evaluate in episodes).
    """
    from coopt_core import cli

    path = run.run_dir / evaluation.file_name
    if path.exists():
        try:
            if json.loads(path.read_text()).get("progress", {}).get("finished", True):
                return None
        except (OSError, ValueError, AttributeError):
            pass  # a damaged file is written again
    text = io.StringIO()
    try:
        with contextlib.redirect_stdout(text):
            cli.cmd_eval([str(run.run_dir), "--seed", str(evaluation.seed), "--episodes", str(evaluation.episodes)])
    except CooptError as exc:
        return f"{run.run_dir}: no fresh-episode evaluation: {exc}"
    return None


__all__ = ["RunSpec", "check_runs", "evaluate", "multirun_args", "parse_filters", "plan_runs", "run_suite", "sweeps"]
