"""A MuJoCo shard stepped by ``mujoco.rollout``, in jobs that a few threads share.

``rollout`` steps a list of homogeneous models (one topology) in C, copying states and sensor
values in and out itself, and releases the GIL while it runs. The robots are grouped by topology
and the groups cut into jobs; each control step, ``nthread`` threads (this one included) take jobs
from a shared queue and run each as one ``rollout`` call with ``nstep = frame_skip``. So a batch of
different designs keeps every core busy whatever its mix of topologies, with a few Python calls
per job rather than per robot. A robot alone in its job is stepped with ``mj_step`` on its own
``MjData`` instead (as :class:`~coopt_mujoco.shard.MujocoShard` does), which takes fewer Python
calls than a ``rollout`` call of one model.

``rollout`` writes its outputs straight into the shard's flat buffer: robot ``i``'s state and
sensor slots (:mod:`coopt_mujoco.layout`) are the last step of its job's output arrays. It steps
scratch ``MjData``, so solver warm starts do not carry over between control steps (no measurable
cost here) and the robot's own ``MjData`` is brought up to date only for rendering. MuJoCo resets
diverged data, time included (a ``rollout`` job stops there), and counts a warning: either marks
the robot unstable.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import mujoco
import numpy as np
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask
from coopt_robot.terrain import Terrain
from mujoco import rollout

from coopt_mujoco.compile import topology
from coopt_mujoco.layout import STATE_SPEC, StateLayout
from coopt_mujoco.shard import _BAD_WARNINGS, MujocoShard

_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
_JOBS_PER_THREAD = 4
"""More jobs than threads, so that a thread the scheduler delays holds up little work."""


def size_signature(model: mujoco.MjModel) -> tuple[int, int, int, int]:
    """State, control, dof and sensor sizes: what ``mujoco.rollout`` checks."""
    return (mujoco.mj_stateSize(model, STATE_SPEC), model.nu, model.nv, model.nsensordata)


_STRUCTURE = ("nq", "nv", "nu", "na", "nbody", "njnt", "ngeom", "nsite", "nsensor", "nsensordata", "nM", "nD",
              "nB", "nC", "ntree", "nhfield", "nhfielddata", "neq", "ntendon", "nmocap")


def structure(model: mujoco.MjModel) -> tuple[int, ...]:
    """Sizes that decide ``MjData``'s layout.

    One ``rollout`` call steps all its models on shared scratch ``MjData``, so they must be
    homogeneous: equal state sizes are not enough (two kinematic trees with as many dofs can have
    sparse inertia matrices of different sizes, ``nM``).
    """
    return tuple(int(getattr(model, f)) for f in _STRUCTURE)


class _Job:
    """Robots of one topology stepped by one ``rollout`` call; outputs are views of the buffer."""

    def __init__(self, idx: list[int], models: list[mujoco.MjModel], nstep: int, at: int) -> None:
        self.idx = np.asarray(idx, dtype=np.int64)
        contiguous = bool(np.all(np.diff(self.idx) == 1))
        self.rows = slice(int(idx[0]), int(idx[-1]) + 1) if contiguous else self.idx
        self.models = models
        self.data = [mujoco.MjData(models[0])]  # rollout's scratch data
        self.nstate, self.nu, self.nv, self.nsens = size_signature(models[0])
        n = len(idx)
        self.state0 = np.zeros((n, self.nstate))
        self.ctrl = np.zeros((n, nstep, self.nu))
        self.nstep = nstep
        self.at = at
        """Offset of this job's outputs in the buffer."""
        self.size = n * nstep * (self.nstate + self.nsens)
        self.runner = rollout.Rollout(nthread=0)  # runs on the calling thread

    def slots(self) -> tuple[list[int], list[int]]:
        """Buffer offsets of each robot's state and sensor values: the last of its steps."""
        n, s = len(self.idx), self.nstep
        sens0 = self.at + n * s * self.nstate
        return ([self.at + (j * s + s - 1) * self.nstate for j in range(n)],
                [sens0 + (j * s + s - 1) * self.nsens for j in range(n)])

    def bind(self, buf: np.ndarray) -> None:
        """Carve the output arrays out of the shard's buffer."""
        n, s = len(self.idx), self.nstep
        sens0 = self.at + n * s * self.nstate
        self.out_state = buf[self.at : sens0].reshape(n, s, self.nstate)
        self.out_sens = buf[sens0 : sens0 + n * s * self.nsens].reshape(n, s, self.nsens)

    def run(self, actions: np.ndarray) -> None:
        self.ctrl[:] = actions[self.rows, None, : self.nu]
        np.copyto(self.state0, self.out_state[:, -1])
        # shapes and types are fixed at build, so MuJoCo's argument checks are skipped
        self.runner.rollout(self.models, self.data, self.state0, self.ctrl, nstep=self.nstep,
                            state=self.out_state, sensordata=self.out_sens, skip_checks=True, control_spec=_CTRL)


class _Single:
    """A robot alone in its job: stepped in place on its own ``MjData`` (no ``rollout`` call overhead)."""

    def __init__(self, shard: MujocoShard, i: int, model: mujoco.MjModel, at: int) -> None:
        self.shard, self.i = shard, i
        self.idx = np.array([i], dtype=np.int64)
        self.nstate, self.nu, self.nv, self.nsens = size_signature(model)
        self.at = at
        self.size = self.nstate + self.nsens

    def slots(self) -> tuple[list[int], list[int]]:
        return [self.at], [self.at + self.nstate]

    def bind(self, buf: np.ndarray) -> None:
        pass

    def run(self, actions: np.ndarray) -> None:
        m, d, ctrl, _, state, sens_out, sens, warn, warn_out = self.shard._slots[self.i]
        ctrl[:] = actions[self.i, : self.nu]
        mujoco.mj_step(m, d, self.shard.frame_skip)  # releases the GIL
        mujoco.mj_getState(m, d, state, STATE_SPEC)
        sens_out[:] = sens
        warn_out[:] = warn


class MujocoRolloutShard(MujocoShard):
    """``k`` robots stepped by ``mujoco.rollout`` jobs on ``nthread`` threads.

    Args:
        nthread: Threads (this one included; None: the free cores).
        render_size: Renderer size (see :class:`MujocoShard`).
    """

    def __init__(self, nthread: int | None = None, render_size: tuple[int, int] = (320, 240)) -> None:
        if nthread is None:
            from coopt_core.threads import free_cores

            nthread = free_cores()
        super().__init__(1, render_size)  # the jobs, not single robots, are shared among the threads
        self.threads = max(1, int(nthread))
        self.jobs: list[_Job | _Single] = []
        self._job_pool: ThreadPoolExecutor | None = None

    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        super().build(robots, terrain, task)
        self._dt = task.timestep * task.frame_skip
        if self.threads > 1 and len(self.jobs) > 1 and self._job_pool is None:
            self._job_pool = ThreadPoolExecutor(max_workers=self.threads - 1, thread_name_prefix="coopt-rollout")

    def _make_layout(self, n_joints: int, n_feet: int) -> StateLayout:
        by_topology: dict[tuple, list[int]] = {}
        for i, c in enumerate(self.compiled):
            by_topology.setdefault((topology(c.robot), structure(c.model)), []).append(i)
        n_jobs = 1 if self.threads == 1 else self.threads * _JOBS_PER_THREAD
        chunk = max(1, math.ceil(len(self.compiled) / n_jobs))
        self.jobs, at = [], 0
        for idx in by_topology.values():
            for a in range(0, len(idx), chunk):
                part = idx[a : a + chunk]
                models = [self.compiled[i].model for i in part]
                if len(part) > 1:
                    job: _Job | _Single = _Job(part, models, self.frame_skip, at)
                else:
                    job = _Single(self, part[0], models[0], at)
                self.jobs.append(job)
                at += job.size
        k = len(self.compiled)
        state_at, sens_at = [0] * k, [0] * k
        for job in self.jobs:
            for i, s, t in zip(job.idx, *job.slots()):
                state_at[i], sens_at[i] = s, t
        layout = StateLayout(self.compiled, n_joints, n_feet, slots=(at, state_at, sens_at))
        self._job_of: dict[int, _Job | _Single] = {}
        for job in self.jobs:
            job.bind(layout.buf)
            self._job_of.update((int(i), job) for i in job.idx)
        # the most expensive jobs first, so that the threads finish together
        self.jobs.sort(key=lambda j: -len(j.idx) * j.nv)
        return layout

    def step(self, actions: np.ndarray) -> None:
        t0 = self.layout.time
        todo = iter(self.jobs)  # next() on a list iterator is atomic: threads never take the same job

        def work() -> None:
            for job in todo:
                job.run(actions)

        if self._job_pool is not None:
            futures = [self._job_pool.submit(work) for _ in range(self.threads - 1)]
            work()
            for f in futures:
                f.result()
        else:
            work()
        # diverged: the time went back (a rollout job), or a new warning (a robot stepped in place)
        w = self._warnings
        warn_sum = w[:, _BAD_WARNINGS[0]] + w[:, _BAD_WARNINGS[1]] + w[:, _BAD_WARNINGS[2]]
        self._bad = (self.layout.time < t0 + 0.5 * self._dt) | (warn_sum != self._warn_sum)
        self._warn_sum = warn_sum

    def snapshot_robot(self, i: int) -> dict[str, Any]:
        if not isinstance(self._job_of[i], _Single):  # stepped by rollout: its own MjData lags behind the buffer
            c = self.compiled[i]
            mujoco.mj_setState(c.model, c.data, self.layout.state_view(i), STATE_SPEC)
        return super().snapshot_robot(i)

    def _sync(self, i: int) -> None:
        c = self.compiled[i]
        mujoco.mj_setState(c.model, c.data, self.layout.state_view(i), STATE_SPEC)
        mujoco.mj_forward(c.model, c.data)

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        self._sync(i)
        return super().render(i, width, height)

    def close(self) -> None:
        super().close()
        if self._job_pool is not None:
            self._job_pool.shutdown(wait=True)
            self._job_pool = None
