"""What a run reports besides its files: run loggers for experiment trackers, and engine warnings.

- :class:`RunLogger` (:mod:`~coopt_core.loggers.base`): receives each iteration's record of
  ``metrics.jsonl``, the config and the summary; the built-in ``tensorboard`` and ``mlflow`` loggers
  and third-party ones (the ``register_loggers`` hook) are chosen with the run-level ``loggers`` list.
- :func:`report_engine_warning` (:mod:`~coopt_core.loggers.engine`): a physics engine's warnings,
  counted per iteration on the terminal, their texts in ``coopt.log``.
"""

from coopt_core.loggers.base import DEFAULT_LOGGERS, RunLogger, RunLoggers, build_loggers, split_record
from coopt_core.loggers.engine import EngineWarnings, report_engine_warning

__all__ = ["DEFAULT_LOGGERS", "EngineWarnings", "RunLogger", "RunLoggers", "build_loggers", "report_engine_warning",
           "split_record"]
