"""The ``expert_gait`` baseline: the 4-leg expert design with an offset-sine gait, phase swept.

Both regulators follow ``45 + 45 sin(2 pi t / 4 s + phase_i)`` kPa (continuously, rate-limited and
mapped to the simulator like any command); the hind regulator lags the fore one by the phase
shift, swept from 0 to 180 degrees in steps of 10. The best phase is the result.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.checkpoint import write_json
from coopt_core.errors import ConfigError, IncompatibleComponentsError

if TYPE_CHECKING:
    from coopt_core.run_context import RunContext


def sine_gait_distance(sim, design, task, phase_deg: float, amplitude: float = 45.0, mean: float = 45.0,
                       period: float = 4.0, seconds: float | None = None, mode: str | None = None) -> dict[str, Any]:
    """Distance (cm) travelled forward by ``design`` under the offset-sine gait.

    Regulator 1 leads; regulator 2 lags by ``phase_deg``; regulator 3 stays at 0.

    Returns:
        ``{"distance": cm, "unstable": bool, "trace": (T, 2) [time, forward cm] every 0.1 s}``.
    """
    model = sim.build_model(design, mode)
    seconds = task.episode_seconds if seconds is None else float(seconds)
    fwd = task.forward
    h = model.scene.params.dt
    steps = int(round(seconds / h))
    x0 = model.centre(0)[:2] @ fwd
    p = np.zeros(3)
    dp = sim.rate * h
    phase = np.radians(phase_deg)
    trace = []
    for k in range(steps):
        t = k * h
        w = 2 * np.pi * t / period
        target = np.array([mean + amplitude * np.sin(w), mean + amplitude * np.sin(w - phase), 0.0])
        target = np.clip(target, 0.0, sim.p_max)
        p = p + np.clip(target - p, -dp, dp)
        if not model.step(sim.pressure_map(p)):
            break
        if (k + 1) % 10 == 0:
            trace.append((t + h, (model.centre(0)[:2] @ fwd - x0) / 10.0))
    dist = (model.centre(0)[:2] @ fwd - x0) / 10.0
    return {"distance": 0.0 if model.unstable else float(dist), "unstable": bool(model.unstable),
            "trace": np.asarray(trace)}


class ExpertGait(Algorithm):
    """Sweep the phase shift of the expert sine gait on the expert design.

    Args:
        phase_start: First phase shift (degrees).
        phase_stop: Last phase shift (degrees, inclusive).
        phase_step: Step (degrees).
        amplitude: Sine amplitude (kPa).
        mean: Sine mean (kPa).
        period: Sine period (s).
        design: Design as JSON or the path of a JSON file holding one (a run's ``designs/best.json``);
            default: the space's default, the expert design.
    """

    progress_unit = "phases"
    requires = ()

    def __init__(self, phase_start: float = 0.0, phase_stop: float = 180.0, phase_step: float = 10.0,
                 amplitude: float = 45.0, mean: float = 45.0, period: float = 4.0, design: Any = None) -> None:
        if phase_step <= 0 or phase_stop < phase_start:
            raise ConfigError(f"algorithm phase sweep {phase_start}:{phase_stop}:{phase_step} is empty.")
        self.phases = list(np.arange(phase_start, phase_stop + 1e-9, phase_step).round(6))
        self.amplitude, self.mean, self.period = float(amplitude), float(mean), float(period)
        self.design_json = design
        self.results: list[dict[str, float]] = []

    def setup(self, ctx: RunContext) -> None:
        from coopt_soft_fem.simulator import SoftFemSimulator

        if not isinstance(ctx.simulator, SoftFemSimulator):
            raise IncompatibleComponentsError(
                f"'expert_gait' needs the soft_fem simulator; got '{ctx.simulator.name}'.")
        self.design = ctx.space.default() if self.design_json is None else ctx.space.read_design(self.design_json)

    def step(self, ctx: RunContext) -> dict[str, Any]:
        phase = self.phases[len(self.results)]
        out = sine_gait_distance(ctx.simulator, self.design, ctx.task, phase, self.amplitude, self.mean, self.period)
        self.results.append({"phase": float(phase), "distance": out["distance"], "unstable": out["unstable"]})
        return {"phase": float(phase), "distance": out["distance"], "unstable_episodes": int(out["unstable"])}

    def progress(self) -> tuple[int, int]:
        return len(self.results), len(self.phases)

    def best_so_far(self) -> float | None:
        return max((r["distance"] for r in self.results), default=None)

    def state_dict(self) -> dict[str, Any]:
        return {"results": [dict(r) for r in self.results]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.results = [dict(r) for r in state["results"]]

    def result(self, ctx: RunContext) -> RunResult:
        best = max(self.results, key=lambda r: r["distance"])
        return RunResult(self.design, best["distance"], "distance_cm", [(self.design, best["distance"])],
                         extra={"best_phase": best["phase"], "sweep": self.results})

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        write_json(ctx.run_dir / "phase_sweep.json", self.results)
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, ax = plt.subplots(figsize=(5, 3))
            ax.plot([r["phase"] for r in self.results], [r["distance"] for r in self.results], "o-")
            ax.set_xlabel("phase shift (deg)")
            ax.set_ylabel("distance (cm)")
            fig.tight_layout()
            fig.savefig(ctx.run_dir / "phase_sweep.png", dpi=120)
            plt.close(fig)
        except Exception:  # noqa: BLE001 - a plot is a convenience, the JSON is the result
            pass
