"""Engine warnings: what a physics engine warns about while it steps, counted per iteration.

A simulator hands each warning of its engine to :func:`report_engine_warning` instead of letting the
engine print it (MuJoCo prints "Nan, Inf or huge value in QACC" from C, once for every episode that
diverges: thousands of lines for a design that explodes). While a run collects them
(:class:`EngineWarnings`, the runner), they are counted; after each iteration the runner
prints one line per kind on the terminal and writes the texts, counted, into the run's ``coopt.log``
(:func:`write_engine_report`). Where nothing collects them (a script, a worker process of
``sim.executor=process``), the first warning of each kind goes to stderr in full, then its count at
10, 100, 1,000, ... warnings.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

MAX_TEXTS = 10
"""Distinct texts of one kind written to ``coopt.log`` per iteration (the others are counted)."""


@dataclass
class EngineWarningTally:
    """The warnings of one kind since the last :meth:`EngineWarnings.take`.

    Attributes:
        engine: The engine, e.g. ``"MuJoCo"``.
        kind: What they warn about, without the details, e.g. ``"Nan, Inf or huge value in QACC"``.
        texts: How often each full text came.
    """

    engine: str
    kind: str
    texts: Counter[str] = field(default_factory=Counter)

    @property
    def count(self) -> int:
        """How many warnings of this kind came."""
        return sum(self.texts.values())


class EngineWarnings:
    """A thread-safe tally of engine warnings (engines warn from their own threads).

    :meth:`start` makes it the tally of this process (also ``with EngineWarnings() as tally:``) until
    :meth:`stop`; :func:`report_engine_warning` then counts into it.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._tallies: dict[tuple[str, str], EngineWarningTally] = {}
        self._before: tuple[EngineWarnings | None, int] | None = None

    def start(self) -> EngineWarnings:
        """Collect this process's engine warnings from now on; returns itself."""
        global _collector, _collector_pid
        if self._before is None:
            self._before = (_collector, _collector_pid)
            _collector, _collector_pid = self, os.getpid()
        return self

    def stop(self) -> None:
        """Stop collecting (the tally collecting before :meth:`start` collects again)."""
        global _collector, _collector_pid
        if self._before is not None:
            _collector, _collector_pid = self._before
            self._before = None

    def __enter__(self) -> EngineWarnings:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def add(self, engine: str, kind: str, text: str) -> None:
        """Count one warning."""
        with self._lock:
            tally = self._tallies.setdefault((engine, kind), EngineWarningTally(engine, kind))
            tally.texts[text] += 1

    def take(self) -> list[EngineWarningTally]:
        """The tallies since the last call, most frequent kind first; the tally starts again."""
        with self._lock:
            tallies, self._tallies = list(self._tallies.values()), {}
        return sorted(tallies, key=lambda t: -t.count)


_collector: EngineWarnings | None = None
_collector_pid = -1


def report_engine_warning(engine: str, kind: str, text: str) -> None:
    """Report one warning of a physics engine (safe to call from any thread; never raises).

    Args:
        engine: The engine, e.g. ``"MuJoCo"``.
        kind: What it warns about without the details that vary (the joint, the time), e.g.
            ``"Nan, Inf or huge value in QACC"``: one counted line per kind and iteration.
        text: The engine's full message.
    """
    collector = _collector
    if collector is not None and _collector_pid == os.getpid():
        collector.add(str(engine), str(kind), str(text))
    else:  # nothing collects here (a child process inherits no collector)
        with contextlib.suppress(Exception):
            _print_uncollected(str(engine), str(kind), str(text))


_uncollected: Counter[tuple[str, str]] = Counter()
_uncollected_lock = threading.Lock()


def _print_uncollected(engine: str, kind: str, text: str) -> None:
    """The first warning of a kind in full on stderr, then its count at 10, 100, 1,000, ... times."""
    with _uncollected_lock:
        _uncollected[engine, kind] += 1
        n = _uncollected[engine, kind]
    if n == 1:
        print(f"{engine} warning: {text}", file=sys.stderr)
    elif str(n).strip("0") == "1":
        print(f"{engine} warning '{kind}': {n:,} times so far in process {os.getpid()}", file=sys.stderr)


def engine_warning_lines(tallies: list[EngineWarningTally], when: str) -> tuple[list[str], list[str]]:
    """The terminal's lines (one per kind) and the log's details (the texts, counted) of one part of a
    run, ``when`` (e.g. ``"iteration 12"``)."""
    terminal, details = [], []
    for t in tallies:
        plural = "warning" if t.count == 1 else "warnings"
        terminal.append(f"[coopt] {when}: {t.count:,} {t.engine} {plural} '{t.kind}' (see coopt.log)")
        details.append(f"[coopt]   {t.engine} warnings '{t.kind}' in {when}, by text:")
        for text, n in t.texts.most_common(MAX_TEXTS):
            details.append(f"[coopt]     {n:>7,} x {text}")
        rest = len(t.texts) - MAX_TEXTS
        if rest > 0:
            others = sum(n for _, n in t.texts.most_common()[MAX_TEXTS:])
            details.append(f"[coopt]     and {others:,} warnings with {rest:,} other texts")
    return terminal, details


def write_engine_report(tallies: list[EngineWarningTally], when: str, log: Path,
                        show: Callable[[str], None]) -> None:
    """Show one counted line per kind (``show``, e.g. the terminal) and append the details to ``log``."""
    if not tallies:
        return
    terminal, details = engine_warning_lines(tallies, when)
    for line in terminal:
        show(line)
    with open(log, "a", encoding="utf-8", errors="replace") as fh:
        fh.write("\n".join(details) + "\n")
