"""A terminal progress bar: steps, rate, ETA and the best score so far."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from coopt_core.algorithm import Algorithm


class ProgressBar:
    """Wraps tqdm around an algorithm's :meth:`~coopt_core.algorithm.Algorithm.progress`.

    Args:
        algo: The algorithm being run.
        enabled: Draw nothing when False (not a terminal, or ``progress=false``).
    """

    def __init__(self, algo: Algorithm, enabled: bool = True) -> None:
        self.algo = algo
        self.bar = None
        if enabled:
            from tqdm import tqdm

            done, total = algo.progress()
            self.bar = tqdm(total=total, initial=done, unit=" " + algo.progress_unit, dynamic_ncols=True,
                            unit_scale=True)
        self._last = algo.progress()[0]

    def update(self, metrics: dict[str, Any]) -> None:
        """Advance to the algorithm's current progress."""
        done, _ = self.algo.progress()
        if self.bar is not None:
            self.bar.update(done - self._last)
            best = self.algo.best_so_far()
            if best is not None:
                self.bar.set_postfix(best=f"{best:.4g}")
        self._last = done

    def close(self) -> None:
        """Finish the bar."""
        if self.bar is not None:
            self.bar.close()
