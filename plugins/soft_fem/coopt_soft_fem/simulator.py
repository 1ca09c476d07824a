"""The ``soft_fem`` simulator: our corotational FEM, full order or modularly reduced."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import ConfigError, did_you_mean
from coopt_core.simulator import EpisodicSimulator
from coopt_core.task import Task
from coopt_soft_fem.env import CrawlerEnv, PressureMap
from coopt_soft_fem.fem.contact import FRICTION_SOLVERS, ContactParams
from coopt_soft_fem.fem.mesh import LegGeometry, check_pressure_top
from coopt_soft_fem.fem.model import FullModel
from coopt_soft_fem.fem.reduced import ReducedModel, check_row_precision
from coopt_soft_fem.fem.robot import crawler_scene
from coopt_soft_fem.fem.scene import SimParams
from coopt_soft_fem.reduction.presets import get_preset
from coopt_soft_fem.task import CrawlTask

MODES = ("reduced", "full")


class SoftFemSimulator(EpisodicSimulator):
    """Soft crawlers on our own FEM.

    Args:
        mode: ``"reduced"`` (modular POD + ECSW, cached reduction) or ``"full"``.
        mode_tol: POD tolerance of the reduction to load.
        hyper_tol: ECSW tolerance of the reduction to load.
        preset: A named reduction recipe (:mod:`coopt_soft_fem.reduction.presets`, e.g. ``"accurate"``)
            to load instead of the ``mode_tol`` / ``hyper_tol`` one; None: the tolerances.
        dt: Time step (s).
        rayleigh_mass: Rayleigh mass coefficient.
        rayleigh_stiffness: Rayleigh stiffness coefficient.
        friction: Coulomb coefficient with the floor.
        friction_solver: How each implicit step meets the regularised friction law: ``newton``
            (default; solved by Newton's method to 1e-6 of the Coulomb force) or ``schedule`` (one
            probing solve, three linear solves a step, the law met only approximately; ~2x faster);
            see :class:`~coopt_soft_fem.fem.contact.ContactParams`.
        p_max: Largest regulator pressure (real kPa).
        rate: Regulator slew rate (real kPa/s).
        control_period: Seconds per action.
        pressure_map: ``{"real": [a, b], "sim": [c, d]}``, the affine real -> simulated map.
        tangent_every: Reduced model's tangent refresh interval (steps).
        row_precision: Reduced model's element-row precision: ``auto`` (single for reduced bases),
            ``single`` or ``double`` (see :class:`~coopt_soft_fem.fem.scene.SimParams`).
        leg: Leg geometry overrides (see :class:`~coopt_soft_fem.fem.mesh.LegGeometry`).
        workers: Shards of a batch of designs (None: the cores free when the batch starts; 1: in this
            process). The numbers do not depend on it.
        executor: Where the shards run: ``"process"`` (one local process each) or ``"inline"``.
    """

    accepts: ClassVar[tuple[str, ...]] = ("soft_crawler",)
    tasks: ClassVar[tuple[str, ...]] = ("crawl",)
    task_type: ClassVar[type[Task]] = CrawlTask

    def __init__(self, mode: str = "reduced", mode_tol: float = 0.0032, hyper_tol: float = 0.001,
                 preset: str | None = None, dt: float = 0.01, rayleigh_mass: float = 0.1,
                 rayleigh_stiffness: float = 0.1, friction: float = 1.2, friction_solver: str = ContactParams.solver,
                 p_max: float = 90.0, rate: float = 150.0,
                 control_period: float = 1.0,
                 pressure_map: dict | None = None, tangent_every: int = 1, row_precision: str = "auto",
                 leg: dict | None = None, workers: int | None = 1, executor: str = "process") -> None:
        if mode not in MODES:
            raise ConfigError(f"sim.mode '{mode}' is not a soft_fem mode.{did_you_mean(mode, MODES)} "
                              f"Valid options: {', '.join(repr(m) for m in MODES)}.")
        if not 0 < dt <= 0.05:
            raise ConfigError(f"sim.dt must lie in (0, 0.05] s; got {dt!r}.")
        check_row_precision(row_precision, "sim.row_precision")
        if friction_solver not in FRICTION_SOLVERS:
            raise ConfigError(f"sim.friction_solver '{friction_solver}' is not a friction solver."
                              f"{did_you_mean(friction_solver, FRICTION_SOLVERS)} "
                              f"Valid options: {', '.join(repr(m) for m in FRICTION_SOLVERS)}.")
        self.preset = None if preset is None else get_preset(str(preset))
        if not 0 < p_max <= 200:
            raise ConfigError(f"sim.p_max must lie in (0, 200] kPa; got {p_max!r}.")
        try:
            self.geom = LegGeometry(**(leg or {}))
        except TypeError as exc:
            raise ConfigError(f"sim.leg has an unknown field: {exc}.") from None
        pm = pressure_map or {"real": [10.0, 90.0], "sim": [29.5, 343.5]}
        try:
            self.pressure_map = PressureMap(tuple(pm["real"]), tuple(pm["sim"]))
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"sim.pressure_map must be {{real: [a, b], sim: [c, d]}}; got {pm!r}.") from None
        check_pressure_top(self.geom, float(self.pressure_map(np.array([p_max]))[0]),
                           f"sim.pressure_map (at sim.p_max {p_max:g} real kPa)")
        self.mode = mode
        self.mode_tol, self.hyper_tol = float(mode_tol), float(hyper_tol)
        self.params = SimParams(dt=dt, rayleigh_mass=rayleigh_mass, rayleigh_stiffness=rayleigh_stiffness,
                                contact=ContactParams(friction=friction, solver=friction_solver),
                                tangent_every=int(tangent_every),
                                row_precision=row_precision)
        self.p_max, self.rate, self.control_period = float(p_max), float(rate), float(control_period)
        super().__init__(executor=executor, workers=workers)
        self._reductions = None

    def reductions(self):
        """The (leg, disk) reductions, loaded once from the cache."""
        if self._reductions is None:
            from coopt_soft_fem.reduction.build import load_reductions

            self._reductions = load_reductions(self.geom, self.mode_tol, self.hyper_tol,
                                               float(self.pressure_map(np.array([90.0]))[0]), self.preset)
        return self._reductions

    def build_model(self, design: Design, mode: str | None = None):
        """A full or reduced model of ``design`` (a validated crawler design)."""
        mode = mode or self.mode
        if mode == "full":
            return FullModel(crawler_scene(design, self.geom, self.params))
        leg, dsk = self.reductions()
        return ReducedModel(crawler_scene(design, self.geom, self.params, leg, dsk))

    def _make_env(self, space: DesignSpace, design: Design, task: Task, seed: int | None) -> CrawlerEnv:
        crawl = self._crawl(task)
        return CrawlerEnv(self.build_model(design), crawl.forward, crawl.episode_seconds, self.control_period,
                          self.p_max, self.rate, self.pressure_map)

    @staticmethod
    def _crawl(task: Task) -> CrawlTask:
        assert isinstance(task, CrawlTask)  # check_compatible has refused any other task
        return task

    def _make_batch(self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None):
        if self.mode == "reduced":
            self.reductions()  # loaded once here, so that forked workers share it
        return super()._make_batch(space, designs, task, seed)

    def with_params(self, **changes: Any) -> SoftFemSimulator:
        """A copy with some :class:`SimParams` fields changed (used by tests and benchmarks)."""
        other = object.__new__(SoftFemSimulator)
        other.__dict__.update(self.__dict__)
        other.params = replace(self.params, **changes)
        return other
