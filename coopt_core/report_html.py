"""``report.html``: one self-contained page per run (``coopt report``) or comparison (``coopt compare``).

The page opens from disk in any browser, with no server and no network: plots, the best design's
picture and its video are embedded as ``data:`` URIs (base64), the style sheet is inline, and there is
no script. It shows what the run directory holds and says what it lacks (a run whose simulator renders
nothing has no picture or video of its design).
"""

from __future__ import annotations

import base64
import contextlib
import csv
import datetime
import html
import io
import json
import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from coopt_core.errors import CooptError
from coopt_core.metrics import read_metrics
from coopt_core.run_files import read_json

REPORT = "report.html"
MAX_EMBED_BYTES = 20 * 2**20
"""Files larger than this are named in the report, not embedded (a page of hundreds of MB opens slowly)."""
MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".gif": "image/gif",
        ".svg": "image/svg+xml", ".webp": "image/webp", ".mp4": "video/mp4", ".webm": "video/webm"}
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".gif", ".svg", ".webp")
VIDEO_SUFFIXES = (".mp4", ".webm")
LOG_LINES = 300
"""How many of ``coopt.log``'s last lines the report shows."""
_FRAME = re.compile(r"^(.*?)[_-]?\d+$")
_COMMAND = re.compile(r"^\[coopt\] (coopt \S+(?: .*?)?) \((\d{4}-\d\d-\d\d \d\d:\d\d:\d\d)\)$")
_WARNING = re.compile(r"^\S+:\d+: \w*Warning: ")

STYLE = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: #1d232b;
       max-width: 1180px; margin: 0 auto; padding: 0 24px 48px; background: #fbfbfc; }
header { border-bottom: 1px solid #d8dde3; padding: 20px 0 12px; margin-bottom: 8px; }
h1 { font-size: 24px; margin: 0 0 8px; }
h2 { font-size: 18px; margin: 28px 0 10px; border-bottom: 1px solid #e4e7eb; padding-bottom: 4px; }
code, pre { font: 13px/1.4 ui-monospace, "SFMono-Regular", Menlo, Consolas, monospace; }
pre { background: #f1f3f5; padding: 10px 12px; overflow-x: auto; border-radius: 4px; white-space: pre-wrap; }
.command { background: #f1f3f5; padding: 6px 10px; border-radius: 4px; display: block; margin: 4px 0;
           overflow-wrap: anywhere; }
.verdict { display: inline-block; padding: 4px 12px; border-radius: 14px; font-weight: 600; margin: 6px 0; }
.finished { background: #dcf3e3; color: #14532d; } .unfinished { background: #fdf0d2; color: #713f12; }
.failed { background: #fbdcdc; color: #7f1d1d; }
.note { color: #5b6571; } .absent { color: #8a5a00; }
table { border-collapse: collapse; margin: 4px 0 8px; font-size: 14px; }
th, td { border: 1px solid #dde1e6; padding: 4px 10px; text-align: left; vertical-align: top; }
th { background: #f1f3f5; font-weight: 600; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 8px 0 18px; } figcaption { color: #5b6571; font-size: 13px; margin-top: 2px; }
img, video { max-width: 100%; height: auto; border: 1px solid #e4e7eb; background: #fff; }
.media { display: flex; flex-wrap: wrap; gap: 18px; align-items: flex-start; }
.media img, .media video { height: 300px; width: auto; max-width: 100%; object-fit: contain; }
.cols { display: flex; flex-wrap: wrap; gap: 8px 40px; align-items: flex-start; }
details { margin: 8px 0; } summary { cursor: pointer; font-weight: 600; }
footer { margin-top: 36px; color: #7b8591; font-size: 13px; }
"""


# -- building blocks -------------------------------------------------------------------------
def esc(value: Any) -> str:
    """``value`` as HTML text (quotes escaped, so it is also safe inside attributes)."""
    return html.escape(str(value), quote=True)


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (base64), its type from its suffix."""
    mime = MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def fmt(value: Any) -> str:
    """A table cell: floats to 6 significant digits, integers with thousands separators."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, (dict, list)):
        text = json.dumps(value)
        return text if len(text) <= 200 else text[:197] + "..."
    return str(value)


def _cell(value: Any) -> str:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return f'<td class="num">{esc(fmt(value))}</td>' if number else f"<td>{esc(fmt(value))}</td>"


def key_value_table(items: Iterable[tuple[str, Any]]) -> str:
    """A two-column table of labelled values."""
    rows = "".join(f"<tr><th>{esc(k)}</th>{_cell(v)}</tr>" for k, v in items)
    return f"<table>{rows}</table>" if rows else ""


def table(columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A table with a header row."""
    head = "".join(f"<th>{esc(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(_cell(v) for v in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def details(title: str, body: str, open_: bool = False) -> str:
    """A collapsible section."""
    return f"<details{' open' if open_ else ''}><summary>{esc(title)}</summary>{body}</details>"


def pre(text: str) -> str:
    """Preformatted text."""
    return f"<pre>{esc(text)}</pre>"


def figure(path: Path, root: Path, caption: str = "") -> str:
    """An image or video embedded from ``path``, captioned with its place under ``root``.

    A file over :data:`MAX_EMBED_BYTES`, or one that cannot be read, is named instead.
    """
    rel = _relative(path, root)
    label = f"{esc(rel)}{' — ' + esc(caption) if caption else ''}"
    try:
        size = path.stat().st_size
        if size > MAX_EMBED_BYTES:
            return (f'<p class="absent">{esc(rel)} ({size / 2**20:.0f} MB) is too large to embed; open it '
                    "from the run directory.</p>")
        uri = data_uri(path)
    except OSError as exc:
        return f'<p class="absent">{esc(rel)} cannot be read ({esc(exc.strerror or exc)}).</p>'
    if path.suffix.lower() in VIDEO_SUFFIXES:
        media = f'<video controls loop muted playsinline preload="auto" src="{uri}"></video>'
    else:
        media = f'<img src="{uri}" alt="{esc(rel)}">'
    return f"<figure>{media}<figcaption>{label}</figcaption></figure>"


def page(title: str, body: str) -> str:
    """The whole document: inline style, no scripts, nothing fetched."""
    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M:%S")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{STYLE}</style></head><body>{body}"
            f"<footer>Written by coopt {esc(_coopt_version())} at {stamp}. Self-contained: "
            "every picture and video is embedded, nothing is loaded from elsewhere.</footer></body></html>\n")


def write_page(path: Path, title: str, body: str) -> Path:
    """Write the page to ``path`` atomically (a failed write is a :class:`~coopt_core.checkpoint.FileWriteError`)."""
    from coopt_core.checkpoint import atomic_write_bytes

    atomic_write_bytes(path, page(title, body).encode("utf-8"))
    return path


def _coopt_version() -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version("coopt-core")
    except importlib.metadata.PackageNotFoundError:
        return "(not installed)"


def _relative(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)


# -- what a run directory holds ----------------------------------------------------------------
def _log_lines(run_dir: Path) -> list[str]:
    try:
        return (run_dir / "coopt.log").read_text(errors="replace").splitlines()
    except OSError:
        return []


def run_commands(run_dir: Path) -> list[tuple[str, str]]:
    """``(command, time)`` of each part of a run (``coopt run``, then each ``coopt resume``), from
    ``coopt.log``; for a run without a log, its command rebuilt from Hydra's ``overrides.yaml``."""
    found = [(m.group(1), m.group(2)) for line in _log_lines(run_dir) if (m := _COMMAND.match(line))]
    if found:
        return found
    overrides = run_dir / ".hydra" / "overrides.yaml"
    with contextlib.suppress(Exception):  # a missing or damaged Hydra file: no command to show
        from omegaconf import OmegaConf

        items = OmegaConf.to_container(OmegaConf.load(overrides))
        if isinstance(items, list):
            return [("coopt run " + " ".join(str(i) for i in items), "")]
    return []


def verdict(run_dir: Path, summary: dict[str, Any] | None) -> tuple[str, str]:
    """``(state, sentence)``: ``finished``, ``failed`` (the log's last part ends in an error) or
    ``unfinished``, and one sentence saying how it ended."""
    from coopt_core.runner import run_progress

    lines = _log_lines(run_dir)
    starts = [i for i, line in enumerate(lines) if _COMMAND.match(line)]
    last_part = lines[starts[-1]:] if starts else lines
    warnings = sum(1 for line in lines if _WARNING.match(line))
    noted = f" coopt.log holds {warnings} warning{'s' if warnings != 1 else ''}." if warnings else ""
    if summary is not None:
        used = summary.get("budget_used") or {}
        budget = ""
        if isinstance(used, dict) and "done" in used:
            unit = f" {used.get('unit')}" if used.get("unit") else ""
            budget = f" after {fmt(used.get('done'))} of {fmt(used.get('total'))}{unit}"
        wall = summary.get("wall_time_s")
        took = f" in {float(wall):.1f} s" if isinstance(wall, (int, float)) else ""
        score = f"{summary.get('score_name', 'score')} {fmt(summary.get('best_score'))}"
        return "finished", f"Finished: {score}{budget}{took}.{noted}"
    progress = run_progress(run_dir) or "no checkpoint"
    errors = [line for line in last_part if line.startswith("coopt: error")]
    if errors:
        message = errors[-1][len("coopt: error"):].lstrip(" :").rstrip(". ")
        return "failed", f"Failed ({progress}): {message}.{noted}"
    return "unfinished", (f"Unfinished ({progress}); continue it with: coopt resume {run_dir}.{noted}")


def _frame_series(paths: list[Path]) -> set[Path]:
    """Numbered images of one directory (``frame_000.png``, ...): frames of a video, not pictures."""
    groups: dict[tuple[Path, str, str], list[Path]] = {}
    for p in paths:
        m = _FRAME.match(p.stem)
        if m:
            groups.setdefault((p.parent, m.group(1), p.suffix), []).append(p)
    return {p for members in groups.values() if len(members) >= 3 for p in members}


def design_media(run_dir: Path) -> tuple[list[Path], list[Path], int]:
    """``(pictures, videos, frames left out)`` of the designs under ``run_dir/designs``."""
    root = run_dir / "designs"
    files = sorted(p for p in root.rglob("*") if p.is_file()) if root.is_dir() else []
    images = [p for p in files if p.suffix.lower() in IMAGE_SUFFIXES]
    frames = _frame_series(images)
    videos = [p for p in files if p.suffix.lower() in VIDEO_SUFFIXES]
    return [p for p in images if p not in frames], videos, len(frames)


def plot_files(run_dir: Path) -> list[Path]:
    """The run's plots: ``plots/`` first (``metrics.png`` leading), then images at the top of the run."""
    plots = run_dir / "plots"
    found = sorted((p for p in plots.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES), key=lambda p: (
        p.name != "metrics.png", str(p))) if plots.is_dir() else []
    return found + sorted(p for p in run_dir.glob("*") if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())


def _scalars(record: dict[str, Any]) -> list[tuple[str, Any]]:
    return [(k, v) for k, v in record.items() if isinstance(v, (int, float, str, bool))]


def _read_json_or_none(path: Path) -> Any:
    try:
        return read_json(path)
    except CooptError:
        return None


# -- sections of a run's page ----------------------------------------------------------------
def _header(title: str, commands: list[tuple[str, str]], state: str, sentence: str) -> str:
    shown = "".join(f'<code class="command">{esc(c)}</code>'
                    + (f'<div class="note">started {esc(t)}</div>' if t else "") for c, t in commands)
    if not commands:
        shown = '<p class="note">No command recorded (the run has no coopt.log or .hydra/overrides.yaml).</p>'
    return (f"<header><h1>{esc(title)}</h1>{shown}"
            f'<div class="verdict {esc(state)}">{esc(sentence)}</div></header>')


def _summary_section(summary: dict[str, Any] | None, run_dir: Path) -> str:
    if summary is None:
        return ('<h2>Summary</h2><p class="absent">No summary.json: the run has not finished, so there is no '
                "final score or best design yet.</p>")
    keys = ("space", "sim", "task", "algorithm", "trainer", "distribution", "controller", "seed", "budget")
    items: list[tuple[str, Any]] = [(k, summary[k]) for k in keys if k in summary]
    items.append((f"best score ({summary.get('score_name', 'score')})", summary.get("best_score")))
    used = summary.get("budget_used")
    if isinstance(used, dict):
        items += [(f"budget used ({used.get('unit', '')})", f"{fmt(used.get('done'))} of {fmt(used.get('total'))}"),
                  ("iterations of the loop", used.get("iterations"))]
    items.append(("wall time (s)", summary.get("wall_time_s")))
    if summary.get("cpu_time_s") is not None:  # runs made before CPU time was recorded have none
        items.append(("CPU time (s)", summary.get("cpu_time_s")))
    shown = {*keys, "best_score", "score_name", "budget_used", "wall_time_s", "cpu_time_s", "best_design", "versions",
             "exports"}
    items += [(k, v) for k, v in summary.items() if k not in shown and not isinstance(v, (dict, list))]
    items.append(("run directory", str(run_dir)))
    return "<h2>Summary</h2>" + key_value_table(items)


def _design_section(summary: dict[str, Any] | None) -> str:
    design = summary.get("best_design") if summary else None
    if design is None:
        return ""
    out = ["<h2>Best design</h2>"]
    if isinstance(design, dict) and all(not isinstance(v, (dict, list)) for v in design.values()):
        out.append(key_value_table(design.items()))
    else:
        text = json.dumps(design, indent=1)
        out.append(details(f"design ({len(text):,} characters of JSON)", pre(text), open_=len(text) < 2000))
    exports = summary.get("exports") if summary else None
    if exports:
        out.append('<p class="note">Exported: ' + ", ".join(f"<code>{esc(e)}</code>" for e in exports) + "</p>")
    return "".join(out)


def _media_section(run_dir: Path) -> str:
    out = ["<h2>Picture and video of the best design</h2>"]
    pictures, videos, frames = design_media(run_dir)
    media = [figure(p, run_dir, "picture") for p in pictures] + [figure(v, run_dir, "video") for v in videos]
    if media:
        out.append('<div class="media">' + "".join(media) + "</div>")
    missing = [what for what, found in (("picture", pictures), ("video", videos)) if not found]
    if missing:
        out.append(f'<p class="absent">No {" and no ".join(missing)} of the design in designs/: this run\'s '
                   "simulator or algorithm renders none (or rendering failed; see the log below).</p>")
    if frames:
        out.append(f'<p class="note">{frames} numbered frames in designs/ are left out (the video shows '
                   "them).</p>")
    return "".join(out)


def _columns(*parts: str) -> str:
    return '<div class="cols">' + "".join(f"<div>{p}</div>" for p in parts if p) + "</div>"


def _plots_section(run_dir: Path) -> str:
    plots = plot_files(run_dir)
    if not plots:
        return '<h2>Plots</h2><p class="absent">No plots: metrics.jsonl holds no numbers to draw yet.</p>'
    return "<h2>Plots</h2>" + "".join(figure(p, run_dir) for p in plots)


def _evaluations_section(run_dir: Path) -> str:
    rows = []
    for path in sorted(run_dir.glob("eval*.json")):
        data = _read_json_or_none(path)
        if isinstance(data, dict):
            rows.append((path.name, ", ".join(f"{k}={fmt(v)}" for k, v in data.items() if k != "progress")))
        else:
            rows.append((path.name, "(damaged: not a JSON object)"))
    if not rows:
        return ""
    return "<h2>Evaluations (coopt eval)</h2>" + table(("file", "result"), rows)


def _top_designs_section(run_dir: Path) -> str:
    top = _read_json_or_none(run_dir / "designs" / "top_k.json")
    entries = [t for t in top if isinstance(t, dict)] if isinstance(top, list) else []
    if not entries:
        return ""
    designs = [t.get("design") for t in entries]
    flat = all(isinstance(d, dict) and all(not isinstance(v, (dict, list)) for v in d.values()) for d in designs)
    keys = list(dict.fromkeys(k for d in designs if isinstance(d, dict) for k in d)) if flat else []
    if flat and len(keys) <= 12:  # one column per parameter
        rows = [(i + 1, t.get("score"), *(t["design"].get(k) for k in keys)) for i, t in enumerate(entries)]
        shown = table(("rank", "score", *keys), rows)
    else:
        shown = table(("rank", "score", "design"), [(i + 1, t.get("score"), t.get("design"))
                                                    for i, t in enumerate(entries)])
    count = f"{len(entries)} design{'s' if len(entries) != 1 else ''}"
    return "<h2>Top designs</h2>" + details(f"{count} (designs/top_k.json)", shown,
                                            open_=len(entries) <= 10)


def _metrics_section(run_dir: Path) -> str:
    records = [r for r in read_metrics(run_dir / "metrics.jsonl") if isinstance(r, dict)]
    if not records:
        return '<h2>Last iteration</h2><p class="absent">No metrics.jsonl records.</p>'
    return "<h2>Last iteration</h2>" + details(
        f"iteration {len(records):,} of metrics.jsonl", key_value_table(_scalars(records[-1])))


def _files_section(run_dir: Path, summary: dict[str, Any] | None) -> str:
    parts = []
    config = run_dir / "config.yaml"
    try:
        parts.append(details("Config (config.yaml, resolved)", pre(config.read_text(errors="replace"))))
    except OSError:
        parts.append('<p class="absent">No config.yaml.</p>')
    versions = summary.get("versions") if summary else None
    if isinstance(versions, dict):
        parts.append(details("Versions", table(("package", "version"), sorted(versions.items()))))
    else:
        parts.append('<p class="absent">No versions: they are written to summary.json when the run finishes.</p>')
    lines = _log_lines(run_dir)
    if lines:
        tail = lines[-LOG_LINES:]
        title = f"Log (coopt.log{f', last {LOG_LINES} of {len(lines):,} lines' if len(lines) > LOG_LINES else ''})"
        parts.append(details(title, pre("\n".join(tail))))
    return "<h2>Config, versions and log</h2>" + "".join(parts)


def write_run_report(run_dir: str | Path) -> Path:
    """Write ``run_dir/report.html``: one self-contained page about the run.

    It holds the command(s) and how the run ended, the summary, the best design (its parameters,
    picture and video), every plot, ``coopt eval`` results, the top designs, the last iteration's
    metrics, and collapsible config, versions and log. What the run lacks is said, not left out silently.

    Args:
        run_dir: A run directory (holds ``config.yaml``).

    Returns:
        The path of the page.

    Raises:
        CooptError: ``run_dir`` is not a run directory, its ``summary.json`` is damaged, or the page
            cannot be written.
    """
    from coopt_core.runner import read_summary

    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").is_file():
        raise CooptError(f"'{run_dir}' is not a coopt run directory: it has no config.yaml.")
    summary = read_summary(run_dir)
    state, sentence = verdict(run_dir, summary)
    names = [summary.get(k) for k in ("space", "sim", "algorithm")] if summary else []
    title = "coopt run" + (f": {' / '.join(str(n) for n in names if n)}" if any(names) else f": {run_dir.name}")
    body = "".join([
        _header(title, run_commands(run_dir), state, sentence),
        _columns(_summary_section(summary, run_dir), _design_section(summary)),
        _media_section(run_dir),
        _plots_section(run_dir),
        _evaluations_section(run_dir),
        _top_designs_section(run_dir),
        _metrics_section(run_dir),
        _files_section(run_dir, summary),
    ])
    return write_page(run_dir / REPORT, title, body)


# -- a comparison's page ---------------------------------------------------------------------
def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error):
        return [], []
    return (rows[0], rows[1:]) if rows else ([], [])


def _number(text: str) -> Any:
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and re.fullmatch(r"-?\d+", text.strip()) else value


def write_compare_report(dirs: Sequence[str | Path], out: str | Path | None = None) -> Path:
    """Write ``out/report.html`` about the comparison that ``coopt compare`` wrote into ``out``.

    It shows the table (``compare.csv``, whatever its columns), ``compare.png``, every run with its
    score and a link to its own ``report.html`` where one exists, the runs left out as damaged, and
    the best run's design (picture and video) embedded.

    Args:
        dirs: The run or sweep directories that were compared.
        out: Where the comparison was written (default: the first of ``dirs``, as ``coopt compare``).

    Returns:
        The path of the page.

    Raises:
        CooptError: No readable runs under ``dirs``, or the page cannot be written.
    """
    from coopt_core.compare import find_runs, load_runs

    out = Path(out) if out is not None else Path(dirs[0])
    warned = io.StringIO()
    with contextlib.redirect_stderr(warned):  # the comparison itself has shown these warnings already
        loaded = load_runs(find_runs([Path(d) for d in dirs]))
    command = "coopt compare " + " ".join(str(d) for d in dirs)
    scored = [(float(s["best_score"]), r) for r, (s, _) in loaded.items()
              if isinstance(s.get("best_score"), (int, float)) and math.isfinite(float(s["best_score"]))]
    best = max(scored, key=lambda t: t[0])[1] if scored else None
    columns, rows = _read_csv(out / "compare.csv")
    groups = f" in {len(rows)} group{'s' if len(rows) != 1 else ''}" if columns else ""
    sentence = f"{len(loaded)} run{'s' if len(loaded) != 1 else ''}{groups}"
    if best is not None:
        s = loaded[best][0]
        sentence += f"; highest {s.get('score_name', 'score')}: {fmt(s.get('best_score'))} ({_relative(best, out)})"
    body = [_header("coopt compare", [(command, "")], "finished", sentence + ".")]
    body.append("<h2>Groups</h2>")
    body.append(table(columns, [[_number(v) for v in row] for row in rows]) if columns else
                '<p class="absent">No compare.csv in the output directory.</p>')
    picture = out / "compare.png"
    body.append(figure(picture, out) if picture.is_file() else '<p class="absent">No compare.png.</p>')
    body.append("<h2>Runs</h2>")
    run_rows = []
    for run, (s, _) in sorted(loaded.items(), key=lambda t: str(t[0])):
        report = run / REPORT
        rel = _relative(run, out)
        link = (f'<a href="{esc(_relative(report, out))}">{esc(rel)}</a>' if report.is_file() else esc(rel))
        cells = [s.get("algorithm"), s.get("seed"), s.get("best_score"), s.get("wall_time_s")]
        run_rows.append(f"<tr><td>{link}</td>" + "".join(_cell(c) for c in cells) + "</tr>")
    head = "".join(f"<th>{c}</th>" for c in ("run", "algorithm", "seed", "score", "wall time (s)"))
    body.append(f"<table><tr>{head}</tr>{''.join(run_rows)}</table>")
    if warned.getvalue().strip():
        body.append('<p class="absent">Left out:</p>' + pre(warned.getvalue().strip()))
    if best is not None:
        body.append(f"<h2>Best run: {esc(_relative(best, out))}</h2>")
        body.append(_columns(_design_section(loaded[best][0])) + _media_section(best))
    return write_page(out / REPORT, "coopt compare", "".join(body))


__all__ = ["write_compare_report", "write_run_report"]
