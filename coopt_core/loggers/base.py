"""The run-logger interface: what a run reports to an experiment tracker, and the loggers of one run.

``metrics.jsonl`` is the source of truth of a run; a :class:`RunLogger` receives the same records as
they are written, with the run's progress (its ``progress`` field, e.g. env steps) as the step, and
sends them on to a tracker (TensorBoard, MLflow, ...). A logger that fails is switched off with a
warning and the run goes on: nothing is lost, since every record is in ``metrics.jsonl``.
"""

from __future__ import annotations

import contextlib
import functools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.errors import ConfigError, CooptError, unknown_name

if TYPE_CHECKING:
    from coopt_core.registry import Registry

DEFAULT_LOGGERS = ("tensorboard",)
"""The loggers of a run whose config has no ``loggers`` key (one written by an older coopt)."""
HISTOGRAMS = ("sampled_returns",)
"""Record entries logged as histograms: the returns of the designs sampled in the iteration."""


class RunLogger:
    """Receives what one run reports: its config, one record per iteration, and the final summary.

    The runner calls :meth:`start` once (a fresh run or a resumed one), then :meth:`log_iteration`
    after each record is written to ``metrics.jsonl``, :meth:`log_summary` after ``summary.json``,
    and :meth:`close`. Public methods validate and call the ``_methods`` a tracker implements; each
    has a default, so a logger implements only what its tracker stores.

    Attributes:
        name: The registered name (set by the registry).
    """

    name: str = ""

    def start(self, run_dir: Path, config: Mapping[str, Any], resume_step: int | None) -> None:
        """Open the tracker for the run in ``run_dir``.

        Args:
            run_dir: The run directory (a logger may keep its files there, e.g. ``tb/``).
            config: The resolved run config as plain values (the run's hyper-parameters).
            resume_step: None for a fresh run; for a resumed one, the step (progress) of the checkpoint
                it continues from. Records after that step that the interrupted part logged are
                logged again, and a logger must not show them twice.
        """
        if resume_step is not None and int(resume_step) < 0:
            raise ValueError(f"resume_step must be >= 0 or None; got {resume_step}")
        self._start(Path(run_dir), dict(config), None if resume_step is None else int(resume_step))

    def log_iteration(self, record: Mapping[str, Any]) -> None:
        """One iteration's record, as written to ``metrics.jsonl``; its ``progress`` is the step.

        Raises:
            ValueError: A record without a whole-number ``progress``.
        """
        step = record.get("progress")
        if isinstance(step, bool) or not isinstance(step, (int, np.integer)):
            raise ValueError(f"a record needs a whole-number 'progress' (its step); got {step!r}")
        self._log_record(dict(record), int(step))

    def log_summary(self, summary: Mapping[str, Any], step: int) -> None:
        """The run's ``summary.json``, at the run's final ``step``."""
        self._log_summary(dict(summary), int(step))

    def close(self, finished: bool) -> None:
        """Flush and close the tracker; ``finished`` is False for a run that stopped early or failed."""
        self._close(bool(finished))

    # -- to implement ----------------------------------------------------------------------------
    def _start(self, run_dir: Path, config: dict[str, Any], resume_step: int | None) -> None:
        """Open the tracker (default: nothing)."""

    def _log_record(self, record: dict[str, Any], step: int) -> None:
        """Log one record; the default splits it (:func:`split_record`) into :meth:`_log_scalars` and
        one :meth:`_log_histogram` call per histogram."""
        scalars, histograms = split_record(record)
        self._log_scalars(scalars, step)
        for tag, values in histograms.items():
            self._log_histogram(tag, values, step)

    def _log_scalars(self, scalars: dict[str, float], step: int) -> None:
        """Log the finite numbers of a record (default: nothing)."""

    def _log_histogram(self, tag: str, values: np.ndarray, step: int) -> None:
        """Log a histogram's values, e.g. the returns of the iteration's sampled designs (default: nothing)."""

    def _log_summary(self, summary: dict[str, Any], step: int) -> None:
        """Log the final summary; the default logs its numbers as scalars ``summary/KEY``."""
        numbers = {f"summary/{k}": float(v) for k, v in summary.items() if _finite_number(v)}
        if numbers:
            self._log_scalars(numbers, step)

    def _close(self, finished: bool) -> None:
        """Close the tracker (default: nothing)."""


def _finite_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_)) \
        and math.isfinite(float(value))


def split_record(record: Mapping[str, Any]) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Split a ``metrics.jsonl`` record into scalars and histograms.

    Finite numbers are scalars (``iteration`` and ``progress`` included, so that a tracker plots
    against either); the lists of :data:`HISTOGRAMS` are histograms of their finite values; other
    lists of numbers (a design distribution's mean per parameter, ``design_mean``) give one scalar
    per entry, ``design_mean/0``, ``design_mean/1``, ...; strings (``phase``), booleans and
    non-finite values are left out.

    Returns:
        ``(scalars, histograms)``.
    """
    scalars: dict[str, float] = {}
    histograms: dict[str, np.ndarray] = {}
    for key, value in record.items():
        if _finite_number(value):
            scalars[key] = float(value)
        elif isinstance(value, (list, tuple)):
            if key in HISTOGRAMS:
                values = np.array([float(v) for v in value if _finite_number(v)])
                if values.size:
                    histograms[key] = values
            else:
                scalars.update({f"{key}/{i}": float(v) for i, v in enumerate(value) if _finite_number(v)})
    return scalars, histograms


def flatten_config(config: Mapping[str, Any], prefix: str = "") -> dict[str, str | int | float | bool]:
    """A nested config as ``{"trainer.lr": 0.001, ...}``: hyper-parameters for trackers that take flat
    values (lists become their text, ``None`` becomes ``"null"``)."""
    out: dict[str, str | int | float | bool] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_config(value, name + "."))
        elif isinstance(value, (str, int, float, bool)):
            out[name] = value
        else:
            out[name] = "null" if value is None else str(value)
    return out


class RunLoggers:
    """The loggers of one run, called together; one that fails is closed and switched off with a warning.

    Args:
        loggers: The run's loggers (see :func:`build_loggers`).
    """

    def __init__(self, loggers: Sequence[RunLogger]) -> None:
        self.loggers = list(loggers)
        self._started: list[RunLogger] = []

    def start(self, run_dir: Path, config: Mapping[str, Any], resume_step: int | None) -> None:
        """Start every logger (see :meth:`RunLogger.start`); a :class:`CooptError` stops the run."""
        for logger in self.loggers:
            if self._guard(logger, "start", functools.partial(logger.start, run_dir, config, resume_step)):
                self._started.append(logger)

    def log_iteration(self, record: Mapping[str, Any]) -> None:
        """Hand one record to every started logger."""
        for logger in list(self._started):
            self._guard(logger, "log an iteration", functools.partial(logger.log_iteration, record))

    def log_summary(self, summary: Mapping[str, Any], step: int) -> None:
        """Hand the summary to every started logger."""
        for logger in list(self._started):
            self._guard(logger, "log the summary", functools.partial(logger.log_summary, summary, step))

    def close(self, finished: bool) -> None:
        """Close every started logger (once)."""
        started, self._started = self._started, []
        for logger in started:
            try:
                logger.close(finished)
            except Exception as exc:  # noqa: BLE001 - a tracker's failure never ends the run
                _warn(logger, "close", exc)

    def _guard(self, logger: RunLogger, action: str, call: Callable[[], None]) -> bool:
        """Call ``call``; on failure warn, close the logger and switch it off (False)."""
        try:
            call()
            return True
        except CooptError:
            raise
        except Exception as exc:  # noqa: BLE001 - a tracker's failure never ends the run
            _warn(logger, action, exc)
            if logger in self._started:
                self._started.remove(logger)
            with contextlib.suppress(Exception):  # what it opened before failing; the failure is reported
                logger.close(False)
            return False


def _warn(logger: RunLogger, action: str, exc: BaseException) -> None:
    warnings.warn(
        f"run logger '{logger.name or type(logger).__name__}' failed to {action} ({type(exc).__name__}: {exc}) "
        "and is switched off for this run; metrics.jsonl holds every record.",
        RuntimeWarning, stacklevel=3,
    )


def logger_names(value: Any) -> list[Any]:
    """Validate the run-level ``loggers`` value: a list of logger names or ``{name: ..., KEY: VALUE}`` nodes.

    Raises:
        ConfigError: For a value that is not a list, an entry without a name, or a name given twice.
    """
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if value is None:
        return list(DEFAULT_LOGGERS)
    if not isinstance(value, (list, tuple, ListConfig)):
        raise ConfigError(
            f"The run setting loggers={value!r} is not a list: give the run loggers as a list, e.g. "
            "loggers=[tensorboard], loggers=[tensorboard,mlflow], or loggers=[] for none."
        )
    entries = []
    seen: set[str] = set()
    for entry in value:
        if isinstance(entry, (DictConfig, Mapping)):
            data = OmegaConf.to_container(entry, resolve=True) if isinstance(entry, DictConfig) else dict(entry)
            name = data.get("name") if isinstance(data, dict) else None
        else:
            data, name = entry, entry
        if not isinstance(name, str) or not name:
            raise ConfigError(
                f"The run setting loggers has an entry {entry!r} without a logger name: give a name, e.g. "
                "loggers=[tensorboard], or a name with settings, e.g. loggers=[{name:mlflow,experiment:hopper}]."
            )
        if name in seen:
            raise ConfigError(f"The run setting loggers names the logger '{name}' twice; name each logger once.")
        seen.add(name)
        entries.append(data)
    return entries


def build_loggers(value: Any, registry: Registry) -> RunLoggers:
    """Build the run loggers that the run-level ``loggers`` value names (nothing is opened yet).

    Args:
        value: ``cfg.loggers``: logger names, or ``{name: ..., KEY: VALUE}`` nodes with settings;
            None (a config without the key): :data:`DEFAULT_LOGGERS`.
        registry: The plugin registry.

    Raises:
        ConfigError: A malformed value, an unknown logger ("Did you mean"), an unknown setting.
    """
    loggers = []
    for entry in logger_names(value):
        name = entry if isinstance(entry, str) else entry["name"]
        known = (registry.components["logger"], registry.retired["logger"], registry.conflicts["logger"])
        if not any(name in table for table in known):  # else the registry says what is wrong with it
            raise unknown_name("run logger", name, registry.names("logger"),
                               "Choose run loggers with loggers=[NAME,...], or loggers=[] for none.")
        loggers.append(registry.create_from_config("logger", entry))
    return RunLoggers(loggers)
