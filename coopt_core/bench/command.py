"""``coopt bench SUITE [--out DIR] [--only space=...,method=...] [--dry-run] [OVERRIDE ...]``."""

from __future__ import annotations

import argparse
import fnmatch
import time
from pathlib import Path

from coopt_core.bench.results import BudgetMismatchError, write_results
from coopt_core.bench.runs import check_runs, parse_filters, plan_runs, run_suite
from coopt_core.bench.suite import load_suite, named_suites
from coopt_core.errors import CooptError
from coopt_core.registry import get_registry

DESCRIPTION = """Run a benchmark suite: design spaces x methods x seeds at one budget, each run in
OUT/<space>/<method>/seed<N>. Finished runs are skipped and unfinished ones resumed, so running the
same command again continues where it stopped. Writes leaderboard.md/.csv, runs.csv, ranks.csv and
curves_<space>.png into OUT, and exits with 2 if the methods of a space used different budgets."""


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``coopt bench``."""
    names = ", ".join(named_suites()) or "(none)"
    p = argparse.ArgumentParser(prog="coopt bench", description=DESCRIPTION,
                                epilog="Suite format, built-in suites and outputs: docs/bench.md.")
    p.add_argument("suite", help=f"a built-in suite ({names}), one an installed plugin ships, or the path of a "
                                 "suite file")
    p.add_argument("overrides", nargs="*", metavar="OVERRIDE",
                   help="Hydra overrides for every run, last (they win), e.g. hydra/launcher=basic threads=1")
    p.add_argument("--out", type=Path, default=None, help="the suite's output directory (default: runs/bench/SUITE)")
    p.add_argument("--only", action="append", default=[], metavar="KEY=GLOB[,KEY=GLOB]",
                   help="run only the runs that match (keys space, method, seed; repeat for 'or'), "
                        "e.g. --only space=hopper,method=coopt")
    p.add_argument("--dry-run", action="store_true", help="print the runs and their state; run nothing")
    p.add_argument("--report", action="store_true",
                   help="write the leaderboard and plots from the runs that have finished; run nothing (e.g. "
                        "while a cluster runs the suite)")
    p.add_argument("--budget-tolerance", type=float, default=0.01, metavar="FRACTION",
                   help="how far the budgets the methods of a space spent may differ, as a fraction of the "
                        "smallest (default 0.01: a rollout's overshoot)")
    return p


def cmd_bench(args: list[str]) -> int:
    """``coopt bench``: run (or continue) a suite, then write its leaderboard."""
    ns = parser().parse_intermixed_args(args)
    registry = get_registry()
    registry.warn_broken()
    from coopt_core import hydra_support

    hydra_support.install(registry)
    only = parse_filters(ns.only)
    suite = load_suite(ns.suite, registry, lambda key: not only or any(
        fnmatch.fnmatchcase(key, terms.get("space", "*")) for terms in only))
    out = (ns.out or Path("runs") / "bench" / suite.name).absolute()
    runs = plan_runs(suite, out, only, tuple(ns.overrides))
    check_runs(runs, registry)
    if ns.dry_run:
        for run in runs:
            print(f"[{run.state}] {run.command()}")
        print(f"{len(runs)} run(s) of suite '{suite.name}' in {out}")
        return 0
    from coopt_core.compare import warn

    if ns.report:
        problems = write_results(suite, runs, out, ns.budget_tolerance)
        print(f"[bench] {sum(r.state == 'finished' for r in runs)} of {len(runs)} run(s) finished; leaderboard: "
              f"{out / 'leaderboard.md'}")
        if problems:
            warn("unequal budgets: " + " ".join(problems))
        return 0
    start = time.perf_counter()
    failures, warnings = run_suite(runs, out)
    problems = write_results(suite, runs, out, ns.budget_tolerance)
    for line in warnings:
        warn(line)
    print(f"[bench] {sum(r.state == 'finished' for r in runs)} of {len(runs)} run(s) finished "
          f"({time.perf_counter() - start:.1f} s); leaderboard: {out / 'leaderboard.md'}")
    if failures:
        raise CooptError(f"{len(failures)} run(s) of suite '{suite.name}' did not finish: " + "; ".join(failures)
                         + ". Run the same 'coopt bench' command again to continue them.")
    if problems and not suite.equal_budget:
        warn("unequal budgets (the suite says equal_budget: false): " + " ".join(problems))
    elif problems:
        raise BudgetMismatchError(
            f"The methods of a space did not use the same budget, so the leaderboard in {out} does not compare "
            f"like with like: {' '.join(problems)} Give every method of a space the same budget (e.g. "
            "algorithm.total_steps), or mark a method without a training budget with 'equal_budget: false'.")
    return 0


__all__ = ["cmd_bench", "parser"]
