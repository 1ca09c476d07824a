"""A suite's results: the equal-budget check, a leaderboard per space, learning curves and ranks.

Written into the suite's output directory:

- ``leaderboard.md``: per space, each method's mean ± std over seeds, every seed's score, the
  fresh-episode score (``coopt eval --seed S --episodes N``), the budget used and wall and CPU time per
  run, best first; then the rank table across spaces.
- ``leaderboard.csv`` (one row per space and method), ``runs.csv`` (one row per run), ``ranks.csv``
  (each method's rank in each space and its mean rank).
- ``curves_<space>.png``: each method's training curve against its budget (env steps), mean over seeds
  with every seed drawn thin; and ``<space>/compare.*`` from ``coopt compare`` of the space's runs.

Methods are ranked by the fresh-episode score where every method of the space has one, else by the
runs' own final score. CPU time is the run's ``cpu_time_s`` from ``summary.json`` where the runner
records it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from coopt_core.bench.runs import RunSpec
from coopt_core.bench.suite import Suite
from coopt_core.errors import CooptError
from coopt_core.run_files import read_json


class BudgetMismatchError(CooptError):
    """The methods of a space did not use the same budget (env steps, or gradient steps)."""


@dataclass
class RunResult:
    """What one finished run left: its summary, its fresh-episode score and its curve."""

    spec: RunSpec
    summary: dict[str, Any]
    fresh: float | None

    @property
    def score(self) -> float:
        return float(self.summary.get("best_score", math.nan))

    def value(self, key: str) -> float:
        """The number at ``key`` of ``summary.json`` (dotted for nested keys; a key that itself holds a
        dot, such as ``fail_0.1``, is found too), nan where there is none."""
        node = _lookup(self.summary, key.split("."))
        return float(node) if isinstance(node, (int, float)) and not isinstance(node, bool) else math.nan

    @property
    def budget(self) -> tuple[str, int, int]:
        """``(unit, done, total)`` from ``summary.json``'s ``budget_used``."""
        used = self.summary.get("budget_used") or {}
        return str(used.get("unit", "?")), int(used.get("done", -1)), int(used.get("total", -1))


def _lookup(node: Any, parts: list[str]) -> Any:
    """The value at the dotted path ``parts`` below ``node``, the longest key first; None if absent."""
    if not parts:
        return node
    if not isinstance(node, dict):
        return None
    for i in range(len(parts), 0, -1):
        key = ".".join(parts[:i])
        if key in node:
            found = _lookup(node[key], parts[i:])
            if found is not None:
                return found
    return None


@dataclass
class Row:
    """One method on one space."""

    space: str
    method: str
    algorithm: str
    planned: int
    runs: list[RunResult] = field(default_factory=list)

    def _stats(self, values: list[float]) -> tuple[float, float]:
        values = [v for v in values if math.isfinite(v)]
        if not values:
            return math.nan, math.nan
        mean = sum(values) / len(values)
        return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))

    @property
    def score(self) -> tuple[float, float]:
        """Mean and (population) std of the final scores over seeds."""
        return self._stats([r.score for r in self.runs])

    @property
    def fresh(self) -> tuple[float, float]:
        """Mean and std of the fresh-episode scores (nan without any)."""
        return self._stats([r.fresh for r in self.runs if r.fresh is not None])

    def stats_of(self, key: str) -> tuple[float, float]:
        """Mean and std over seeds of a summary key (:meth:`RunResult.value`)."""
        return self._stats([r.value(key) for r in self.runs])

    def mean_of(self, key: str) -> float:
        values = [float(r.summary[key]) for r in self.runs if isinstance(r.summary.get(key), (int, float))]
        return sum(values) / len(values) if values else math.nan


def collect(runs: list[RunSpec], suite: Suite) -> dict[str, list[Row]]:
    """The finished runs by space and method (methods without a finished run are left out)."""
    from coopt_core.runner import read_summary

    rows: dict[tuple[str, str], Row] = {}
    for spec in runs:
        row = rows.setdefault((spec.space, spec.method),
                              Row(spec.space, spec.method, suite.methods[spec.method].algorithm, 0))
        row.planned += 1
        try:
            summary = read_summary(spec.run_dir)
        except CooptError as exc:
            from coopt_core.compare import warn

            warn(f"skipping run '{spec.run_dir}': {exc}")
            continue
        if summary is None:
            continue
        fresh = None
        if spec.evaluation is not None and (spec.run_dir / spec.evaluation.file_name).exists():
            try:
                value = read_json(spec.run_dir / spec.evaluation.file_name).get("best_score")
                fresh = float(value) if isinstance(value, (int, float)) else None
            except (CooptError, AttributeError):
                fresh = None
        row.runs.append(RunResult(spec, summary, fresh))
    out: dict[str, list[Row]] = {}
    for row in rows.values():
        if row.runs:
            out.setdefault(row.space, []).append(row)
    return out


def check_budgets(rows: dict[str, list[Row]], tolerance: float = 0.01) -> list[str]:
    """Why the methods of a space did not use the same budget (empty when they did).

    Within a space, every run of a method with ``equal_budget`` must count the same unit (env steps,
    iterations) and have spent the same amount of it (``budget_used.done`` of ``summary.json``), to
    within ``tolerance`` of the smallest: trainers end a budget at the end of a rollout, so a run may
    overshoot its total a little.
    """
    problems = []
    for space, space_rows in rows.items():
        budgets = {(r.spec.method, r.spec.seed): r.budget for row in space_rows for r in row.runs
                   if r.spec.equal_budget}
        if not budgets:
            continue
        listing = "; ".join(f"{m} seed {s}: {done:,} {unit}" for (m, s), (unit, done, _) in sorted(budgets.items()))
        spent = [done for _, done, _ in budgets.values()]
        if len({unit for unit, _, _ in budgets.values()}) > 1:
            problems.append(f"space '{space}': the methods count their budgets in different units ({listing}).")
        elif max(spent) > min(spent) * (1 + tolerance):
            problems.append(f"space '{space}': the methods spent different budgets ({listing}; tolerance "
                            f"{tolerance:.2%}).")
    return problems


def rank(rows: list[Row]) -> tuple[list[Row], str]:
    """The rows best first, and what they are ranked by (``"fresh"`` or ``"score"``)."""
    by = "fresh" if all(math.isfinite(r.fresh[0]) for r in rows) else "score"
    key = (lambda r: r.fresh[0]) if by == "fresh" else (lambda r: r.score[0])
    return sorted(rows, key=lambda r: -key(r) if math.isfinite(key(r)) else math.inf), by


def _num(value: float, digits: int = 4) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _pm(stats: tuple[float, float], n: int) -> str:
    mean, std = stats
    if not math.isfinite(mean):
        return ""
    return f"{mean:.4g}" if n == 1 else f"{mean:.4g} ± {std:.2g}"


def _seed_scores(row: Row, fresh: bool = False) -> str:
    values = [(r.spec.seed, r.fresh if fresh else r.score) for r in row.runs]
    return " / ".join(f"{_num(v) if v is not None else '-'} (s{s})" for s, v in values)


def _budget(row: Row) -> str:
    used = sorted({(u, d) for u, d, _ in (r.budget for r in row.runs)})
    return ", ".join(f"{d:,} {u}" for u, d in used)


def write_results(suite: Suite, runs: list[RunSpec], out: Path, tolerance: float = 0.01) -> list[str]:
    """Write the leaderboard, the CSV files, the curves and the rank table into ``out``.

    Returns:
        The budget problems (:func:`check_budgets`), also listed in ``leaderboard.md``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = collect(runs, suite)
    problems = check_budgets(rows, tolerance)
    ranked = {space: rank(space_rows) for space, space_rows in rows.items()}
    md = [f"# Benchmark suite '{suite.name}'", ""]
    if suite.description:
        md += [suite.description.strip(), ""]
    md += [f"Suite file: `{suite.path}`. Score: each run's own final score (`best_score` of summary.json); fresh: "
           "`coopt eval RUN --seed S --episodes N` on new episodes. Times are per run.", ""]
    if problems:
        md += ["**Unequal budgets:**", "", *[f"- {p}" for p in problems], ""]
    leaderboard: list[dict[str, Any]] = []
    for space, (space_rows, by) in ranked.items():
        entry = suite.spaces[space]
        evaluation = entry.evaluation
        md += [f"## {space}", "",
               f"Space `{entry.space}`, budget `{entry.budget}`; ranked by the "
               f"{'fresh-episode score' if by == 'fresh' else 'final score'}"
               + (f"; fresh: seed {evaluation.seed}, {evaluation.episodes} episodes" if evaluation else "") + ".", "",
               "| rank | method | algorithm | runs | score mean ± std | every seed | fresh mean ± std "
               "| fresh, every seed | " + "".join(f"{c} mean ± std | " for c in entry.columns)
               + "budget used | wall s/run | CPU s/run |",
               "|---:|---|---|---:|---:|---|---:|---|" + "---:|" * len(entry.columns) + "---|---:|---:|"]
        for i, row in enumerate(space_rows, 1):
            fresh_runs = sum(r.fresh is not None for r in row.runs)
            extra = "".join(f"{_pm(row.stats_of(c), sum(math.isfinite(r.value(c)) for r in row.runs))} | "
                            for c in entry.columns)
            md.append(f"| {i} | {row.method} | {row.algorithm} | {len(row.runs)}/{row.planned} | "
                      f"{_pm(row.score, len(row.runs))} | {_seed_scores(row)} | {_pm(row.fresh, fresh_runs)} | "
                      f"{_seed_scores(row, True) if evaluation else ''} | {extra}"
                      f"{_budget(row)} | {_num(row.mean_of('wall_time_s'))} | {_num(row.mean_of('cpu_time_s'))} |")
            leaderboard.append({
                "space": space, "rank": i, "ranked_by": by, "method": row.method, "algorithm": row.algorithm,
                "runs": len(row.runs), "planned": row.planned, "score_name": row.runs[0].summary.get("score_name", ""),
                "mean": row.score[0], "std": row.score[1],
                "scores": ";".join(_num(r.score, 8) for r in row.runs),
                "seeds": ";".join(str(r.spec.seed) for r in row.runs),
                "fresh_mean": row.fresh[0], "fresh_std": row.fresh[1],
                "fresh_scores": ";".join(_num(r.fresh, 8) if r.fresh is not None else "" for r in row.runs),
                "budget_unit": row.runs[0].budget[0], "budget_done": ";".join(str(r.budget[1]) for r in row.runs),
                "wall_time_s": row.mean_of("wall_time_s"), "cpu_time_s": row.mean_of("cpu_time_s"),
                **{f"{c}_{stat}": value for c in entry.columns
                   for stat, value in zip(("mean", "std"), row.stats_of(c))},
            })
        curves = plot_curves(space, space_rows, out / f"curves_{space}.png")
        md += ["", f"![learning curves]({curves.name})" if curves else "(no training curves)", ""]
    methods = list(dict.fromkeys(row.method for space_rows, _ in ranked.values() for row in space_rows))
    spaces = list(ranked)
    ranks = {(row.method, space): i for space, (space_rows, _) in ranked.items() for i, row in enumerate(space_rows, 1)}
    rank_rows: list[dict[str, Any]] = []
    for method in methods:
        mine = [ranks[(method, s)] for s in spaces if (method, s) in ranks]
        rank_rows.append({"method": method, **{s: ranks.get((method, s), "") for s in spaces},
                          "mean_rank": sum(mine) / len(mine), "spaces": len(mine)})
    rank_rows.sort(key=lambda r: (r["mean_rank"], -r["spaces"]))
    md += ["## Ranks across spaces", "", "| method | " + " | ".join(spaces) + " | mean rank |",
           "|---|" + "---:|" * (len(spaces) + 1)]
    md += [f"| {r['method']} | " + " | ".join(str(r[s]) for s in spaces) + f" | {r['mean_rank']:.2f} |"
           for r in rank_rows]
    _write_csv(out / "leaderboard.csv", leaderboard)
    _write_csv(out / "ranks.csv", rank_rows)
    _write_csv(out / "runs.csv", [_run_row(r, suite.spaces[space].columns) for space, space_rows in rows.items()
                                  for row in space_rows for r in row.runs])
    (out / "leaderboard.md").write_text("\n".join(md) + "\n")
    _compare_spaces(out, rows)
    return problems


def _run_row(run: RunResult, columns: tuple[str, ...] = ()) -> dict[str, Any]:
    unit, done, total = run.budget
    return {"space": run.spec.space, "method": run.spec.method, "seed": run.spec.seed, "score": run.score,
            "fresh": run.fresh, **{c: run.value(c) for c in columns}, "budget_unit": unit, "budget_done": done,
            "budget_total": total, "wall_time_s": run.summary.get("wall_time_s"),
            "cpu_time_s": run.summary.get("cpu_time_s"), "run_dir": str(run.spec.run_dir)}


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    columns = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()})


def _curve(run: RunResult) -> tuple[str, list[float], list[float]] | None:
    """``(metric, budget spent, values)`` of a run's training curve; None without points."""
    from coopt_core.compare import training_curve

    curve = training_curve(run.spec.run_dir)
    return curve if curve is not None and curve[1] else None


def plot_curves(space: str, rows: list[Row], path: Path) -> Path | None:
    """Each method's training curve against its budget, mean over seeds (every seed thin); None without curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    curves = {row.method: [c for c in (_curve(r) for r in row.runs) if c is not None] for row in rows}
    if not any(curves.values()):
        return None
    fig, ax = plt.subplots(figsize=(7, 4.2))
    metric, unit = "", rows[0].runs[0].budget[0]
    for k, (method, runs) in enumerate(curves.items()):
        if not runs:
            continue
        metric = runs[0][0]
        marker = "o" if max(len(xs) for _, xs, _ in runs) < 30 else None  # a short run's few points stay visible
        for _, xs, ys in runs:
            ax.plot(xs, ys, color=f"C{k}", lw=0.7, alpha=0.35, marker=marker, ms=3)
        grid = np.linspace(max(min(xs) for _, xs, _ in runs), min(max(xs) for _, xs, _ in runs), 100)
        mean = np.mean([np.interp(grid, xs, ys) for _, xs, ys in runs], axis=0)
        label = f"{method} ({len(runs)} seed{'s' * (len(runs) > 1)})"
        ax.plot(grid, mean, color=f"C{k}", lw=1.8, marker=marker, markevery=99, label=label)
    ax.set_xlabel(unit)
    ax.set_ylabel(metric)
    ax.set_title(f"{space}: training curves")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _compare_spaces(out: Path, rows: dict[str, list[Row]]) -> None:
    """``coopt compare`` of each space's finished runs into ``OUT/<space>/`` (``compare.*``, and the
    comparison's ``report.html`` where :mod:`coopt_core.report_html` is installed)."""
    from coopt_core.compare import compare, warn

    for space in rows:
        try:
            compare([out / space], out / space)
            write_html_report(out / space)
        except CooptError as exc:
            warn(f"no comparison of space '{space}': {exc}")


def write_html_report(space_dir: Path) -> Path | None:
    """``report.html`` of one space's comparison (:func:`coopt_core.report_html.write_compare_report`);
    None where that module is not installed."""
    try:
        from coopt_core.report_html import write_compare_report
    except ImportError:
        return None
    return write_compare_report([space_dir], space_dir)


__all__ = ["BudgetMismatchError", "check_budgets", "collect", "plot_curves", "rank", "write_results"]
