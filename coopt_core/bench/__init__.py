"""``coopt bench SUITE``: a benchmark suite of design spaces × methods × seeds at one budget.

A suite is a YAML file (:mod:`coopt_core.bench.suite`); its runs are Hydra multiruns of ``coopt run``
into one stable directory per (space, method, seed), so an interrupted suite resumes where it stopped
(:mod:`coopt_core.bench.runs`); the finished runs become a leaderboard per space, learning curves and a
rank table across spaces (:mod:`coopt_core.bench.results`). ``docs/bench.md`` describes the format.
"""

from __future__ import annotations

from coopt_core.bench.results import BudgetMismatchError, check_budgets, write_results
from coopt_core.bench.runs import RunSpec, plan_runs, run_suite
from coopt_core.bench.suite import Evaluation, Method, SpaceEntry, Suite, load_suite, named_suites

__all__ = ["BudgetMismatchError", "Evaluation", "Method", "RunSpec", "SpaceEntry", "Suite", "named_suites",
           "check_budgets", "load_suite", "plan_runs", "run_suite", "write_results"]
