"""``coopt compare``: aggregate finished runs (or whole sweeps) into one table and a plot.

Runs are grouped by every config key that differs between them; the table and the plot name only
the keys that the command lines changed (the overrides Hydra records in each run's
``.hydra/overrides.yaml``): a sweep over ``+algorithm=coopt,fixed_design`` shows the algorithm, not
each key in which the two algorithms' configs differ. Without that record for every run, or where
those keys would not tell the groups apart, every differing key is shown.

A run whose ``summary.json`` or ``config.yaml`` is damaged is named in a warning on stderr and left
out; the others are compared.
"""

from __future__ import annotations

import csv
import math
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from coopt_core.errors import ConfigError, CooptError
from coopt_core.metrics import read_metrics
from coopt_core.run_files import read_config, read_json

IGNORED_KEYS = {"hydra", "progress", "threads"}
"""Top-level config keys that never separate groups of runs."""
SEED_KEY = "seed"
"""Seeds never separate groups either, at any depth: component seeds (``distribution.seed: ${seed}``)
follow the run's."""
COLUMN_GROUPS = ("space", "sim", "algorithm")
"""Config groups that are columns of every table (from ``summary.json``)."""


def find_runs(dirs: Sequence[Path]) -> list[Path]:
    """Every run directory (one holding ``summary.json``) at or below ``dirs``."""
    runs: list[Path] = []
    for d in dirs:
        d = Path(d)
        if not d.exists():
            raise CooptError(f"'{d}' does not exist; give run directories or sweep directories.")
        runs.extend(sorted(p.parent for p in d.rglob("summary.json")))
    if not runs:
        raise CooptError(f"No finished runs (summary.json) under {', '.join(str(d) for d in dirs)}.")
    return list(dict.fromkeys(runs))


def _flat(cfg: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(cfg, dict):
        for k, v in cfg.items():
            if (k in IGNORED_KEYS and not prefix) or k == SEED_KEY:
                continue
            out.update(_flat(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = cfg
    return out


def _config(run: Path) -> dict[str, Any]:
    path = run / "config.yaml"
    if not path.exists():
        return {}
    data = OmegaConf.to_container(read_config(path), resolve=False)
    return _flat(data) if isinstance(data, dict) else {}


def recorded_overrides(run: Path) -> dict[str, str] | None:
    """The overrides of the command line that made a run, as Hydra recorded them
    (``.hydra/overrides.yaml``): ``{key: value}``, a config group's override under the group's name;
    None where the run has no readable record."""
    path = run / ".hydra" / "overrides.yaml"
    try:
        data = OmegaConf.to_container(OmegaConf.load(path)) if path.is_file() else None
    except Exception:  # noqa: BLE001 - a damaged record is no record; the table falls back
        return None
    if not isinstance(data, list):
        return None
    out = {}
    for item in data:
        key, sep, value = str(item).lstrip("+~").partition("=")
        if sep:
            out[key] = value
    return out


def shown_keys(varying: list[str], records: Sequence[dict[str, str] | None]) -> list[str]:
    """The config keys that name what the command lines changed, among the keys that ``varying``
    lists as differing between runs; ``varying`` itself where a run has no record.

    An override that differs between the records shows its key (``trainer.lr``, and the keys below it
    for a mapping), or ``GROUP.name`` for a config group (``+trainer=ppo,sac``), except for the groups
    that are columns anyway (:data:`COLUMN_GROUPS`).
    """
    present = [r for r in records if r is not None]
    if not records or len(present) < len(records):
        return varying
    changed = {k for r in present for k in r if len({other.get(k) for other in present}) > 1}
    shown = []
    for key in varying:
        group = key[: -len(".name")] if key.endswith(".name") else None
        if group in changed:
            if group not in COLUMN_GROUPS:
                shown.append(key)
        elif any(key == c or (key.startswith(c + ".") and f"{c}.name" not in varying) for c in changed):
            shown.append(key)
    return shown


def _summary(run: Path) -> dict[str, Any]:
    """A run's ``summary.json``, checked to be a mapping whose numbers are numbers."""
    path = run / "summary.json"
    data = read_json(path)
    if not isinstance(data, dict):
        raise ConfigError(f"'{path}' is not a run summary: it holds a {type(data).__name__}, not a mapping.")
    for key in ("best_score", "wall_time_s"):
        if key in data and not _is_number(data[key]):
            raise ConfigError(f"'{path}' is not a valid run summary: {key} is {data[key]!r}, not a number.")
    return data


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def warn(message: str) -> None:
    """One warning line on stderr, in the CLI's style."""
    print(f"coopt: warning: {message}", file=sys.stderr)


def load_runs(runs: Sequence[Path]) -> dict[Path, tuple[dict[str, Any], dict[str, Any]]]:
    """``{run: (summary, flat config)}`` of the runs whose files are readable; the others are named in
    a warning and left out.

    Raises:
        CooptError: When no run is readable.
    """
    out: dict[Path, tuple[dict[str, Any], dict[str, Any]]] = {}
    for run in runs:
        try:
            out[run] = (_summary(run), _config(run))
        except CooptError as exc:
            warn(f"skipping run '{run}': {exc}")
    if not out:
        raise CooptError(
            f"None of the {len(runs)} runs found can be compared: their summary.json or config.yaml files are "
            "damaged (see the warnings above). Re-run them, or give other directories."
        )
    return out


def compare(dirs: Sequence[Path], out: Path | None = None) -> str:
    """Build the comparison of the runs under ``dirs``.

    Runs whose configs differ only in seeds (``seed`` and any component's ``seed``) form one group;
    each group gets mean ± std of the final
    score over its seeds. Writes ``compare.csv``, ``compare.md`` and ``compare.png`` into ``out``
    (default: the first directory).

    Returns:
        The markdown table.
    """
    loaded = load_runs(find_runs(dirs))
    runs = list(loaded)
    configs = {r: loaded[r][1] for r in runs}
    keys = sorted({k for c in configs.values() for k in c})
    varying = [k for k in keys if len({str(configs[r].get(k)) for r in runs}) > 1]
    groups: dict[tuple[str, ...], list[Path]] = {}
    for r in runs:
        groups.setdefault(tuple(str(configs[r].get(k)) for k in varying), []).append(r)
    rows = []
    for key, members in groups.items():
        summaries = [loaded[m][0] for m in members]
        scores = [float(s["best_score"]) for s in summaries if "best_score" in s]
        mean = sum(scores) / len(scores) if scores else float("nan")
        std = math.sqrt(sum((x - mean) ** 2 for x in scores) / len(scores)) if scores else float("nan")
        first = summaries[0]
        rows.append({
            **{"space": first.get("space"), "sim": first.get("sim"), "algorithm": first.get("algorithm")},
            **dict(zip(varying, key)),
            "score": first.get("score_name", "score"),
            "mean": mean, "std": std, "runs": len(members), "_scores": scores,
            "seeds": ",".join(str(s.get("seed")) for s in summaries),
            "wall_time_s": sum(float(s.get("wall_time_s", 0)) for s in summaries) / max(1, len(summaries)),
            "_members": members,
        })
    rows.sort(key=lambda r: -r["mean"] if r["mean"] == r["mean"] else math.inf)
    shown = shown_keys(varying, [recorded_overrides(r) for r in runs])
    if len({tuple(str(row.get(k)) for k in [*COLUMN_GROUPS, *shown]) for row in rows}) < len(rows):
        shown = varying  # the recorded overrides do not tell the groups apart: show every difference
    columns = list(dict.fromkeys([*COLUMN_GROUPS, *shown, "score", "mean", "std", "runs", "seeds", "wall_time_s"]))
    out = Path(out) if out is not None else Path(dirs[0])

    def fmt(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    md = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    md += ["| " + " | ".join(fmt(row.get(c)) for c in columns) + " |" for row in rows]
    table = "\n".join(md)
    target = out
    try:
        out.mkdir(parents=True, exist_ok=True)
        target = out / "compare.csv"
        with open(target, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(columns)
            for row in rows:
                writer.writerow([row.get(c) for c in columns])
        target = out / "compare.md"
        target.write_text(table + "\n")
        target = out / "compare.png"
        _plot(rows, shown, target)
    except OSError as exc:
        raise CooptError(f"Cannot write '{target}': {exc.strerror or exc}. Choose another place with "
                         "--out DIR.") from None
    return table


def plot_labels(rows: list[dict[str, Any]], varying: list[str]) -> list[str]:
    """Short names of the groups: the algorithm, then the settings that tell its groups apart.

    A varying key is shown for a row only if it is set there and differs between groups of the same
    algorithm (``algorithm.warmup_steps`` next to ``fixed_design`` or a key every ``coopt`` group shares
    would only be noise).
    """
    labels = []
    for row in rows:
        same = [r for r in rows if r["algorithm"] == row["algorithm"]]
        parts = [f"{k.split('.')[-1]}={row.get(k)}" for k in varying
                 if k not in ("algorithm", "algorithm.name") and str(row.get(k)) != "None"
                 and len({str(r.get(k)) for r in same}) > 1]
        labels.append(textwrap.fill(", ".join([str(row["algorithm"]), *parts]), 38))
    return labels


def training_curve(run_dir: Path) -> tuple[str, list[float], list[float]] | None:
    """``(metric, progress, values)`` of a run's training curve from its ``metrics.jsonl``:
    ``return_mean``, else ``loss`` (non-finite values left out); None for a run without either, or
    whose file cannot be read (a warning names it)."""
    try:
        recs = [r for r in read_metrics(run_dir / "metrics.jsonl") if isinstance(r, dict)]
    except (OSError, UnicodeDecodeError) as exc:
        warn(f"no training curve for '{run_dir}': '{run_dir / 'metrics.jsonl'}' cannot be read ({exc}).")
        return None
    key = next((k for k in ("return_mean", "loss") if any(k in r for r in recs)), None)
    if key is None:
        return None
    raw: list[tuple[Any, Any]] = [(r.get("progress", r.get("iteration")), r[key]) for r in recs if key in r]
    points = [(float(x), float(y)) for x, y in raw if _is_number(x) and _is_number(y) and math.isfinite(y)]
    return key, [x for x, _ in points], [y for _, y in points]


def _curves(members: list[Path]) -> list[tuple[str, list[float], list[float]]]:
    """The training curve of each run that has one (:func:`training_curve`)."""
    return [c for c in map(training_curve, members) if c is not None]


def _plot(rows: list[dict[str, Any]], varying: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = plot_labels(rows, varying)
    curves = [_curves(row["_members"]) for row in rows]
    has_curves = any(curves)
    height = max(2.6, 0.75 * len(rows) + 1.4)
    fig, axes = plt.subplots(1, 2 if has_curves else 1, figsize=(11 if has_curves else 6.5, height), squeeze=False)
    ax_bar = axes[0, 0]
    ys = range(len(rows))
    ax_bar.barh(ys, [r["mean"] for r in rows], xerr=[r["std"] for r in rows], color="#9db4d6", capsize=3,
                label="mean ± std")
    for y, row in zip(ys, rows):  # every seed's score, so the spread is visible
        ax_bar.scatter(row["_scores"], [y] * len(row["_scores"]), color="#1f3b70", s=18, zorder=3,
                       label="one seed" if y == 0 else None)
        ax_bar.annotate(f"{row['mean']:.4g}", (row["mean"], y), xytext=(4, 8), textcoords="offset points",
                        fontsize=8)
    ax_bar.set_yticks(list(ys), labels, fontsize=8)
    ax_bar.invert_yaxis()
    ax_bar.set_xlabel(f"final {rows[0]['score']} over seeds")
    ax_bar.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, frameon=False)
    if has_curves:
        ax_curve = axes[0, 1]
        for k, (label, runs) in enumerate(zip(labels, curves)):
            for i, (key, xs, vals) in enumerate(runs):
                name = label.replace("\n", " ") if i == 0 else None
                ax_curve.plot(xs, vals, lw=1, alpha=0.8, color=f"C{k}", label=name)
                ax_curve.set_ylabel(key)
        ax_curve.set_xlabel("progress")
        ax_curve.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
