"""The ``tensorboard`` run logger: TensorBoard event files in the run directory (``<run>/tb/``).

``tensorboard --logdir runs/`` then shows every run: each metric of ``metrics.jsonl`` against the
run's progress (env steps for the co-optimization), the returns of each iteration's sampled designs
as histograms, the config and the summary as text.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from coopt_core.loggers.base import RunLogger

EVENTS = "events.out.tfevents.*"


class TensorBoardLogger(RunLogger):
    """Writes TensorBoard event files into ``<run>/<directory>``.

    A resumed run starts a new event file that purges (TensorBoard's ``purge_step``) what the
    interrupted part logged after its last checkpoint, so that no step is shown twice; a run started
    over in its directory removes the event files of the earlier start.

    Args:
        directory: The folder inside the run directory.
    """

    def __init__(self, directory: str = "tb") -> None:
        if not directory or Path(directory).is_absolute() or ".." in Path(directory).parts:
            from coopt_core.errors import ConfigError

            raise ConfigError(f"The tensorboard logger's directory must be a folder inside the run directory, "
                              f"e.g. 'tb'; got {directory!r}.")
        self.directory = directory
        self._writer: Any = None

    def _start(self, run_dir: Path, config: dict[str, Any], resume_step: int | None) -> None:
        from torch.utils.tensorboard import SummaryWriter

        log_dir = run_dir / self.directory
        if resume_step is None:  # a fresh start: events of an earlier start belong to its deleted records
            for stale in log_dir.glob(EVENTS):
                stale.unlink()
        self._writer = SummaryWriter(str(log_dir), purge_step=None if resume_step is None else resume_step + 1)
        if resume_step is None:
            self._writer.add_text("config", _code_block(json.dumps(config, indent=2, default=str)), 0)

    def _log_record(self, record: dict[str, Any], step: int) -> None:
        super()._log_record(record, step)
        self._writer.flush()  # a killed run keeps what its metrics.jsonl has

    def _log_scalars(self, scalars: dict[str, float], step: int) -> None:
        for tag, value in scalars.items():
            self._writer.add_scalar(tag, value, step)

    def _log_histogram(self, tag: str, values: np.ndarray, step: int) -> None:
        self._writer.add_histogram(tag, values, step)

    def _log_summary(self, summary: dict[str, Any], step: int) -> None:
        super()._log_summary(summary, step)
        self._writer.add_text("summary", _code_block(json.dumps(summary, indent=2, default=str)), step)

    def _close(self, finished: bool) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def _code_block(text: str) -> str:
    """Text that TensorBoard's markdown shows as written (four-space indent)."""
    return "\n".join("    " + line for line in text.splitlines())
