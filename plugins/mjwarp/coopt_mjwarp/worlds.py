"""Robots of one structure as the worlds of one batched MuJoCo Warp model.

Every robot is compiled to an ``MjModel`` exactly as the ``mujoco`` simulator compiles it
(:func:`coopt_mujoco.compile.compile_robot`). Robots whose models agree in every field that MuJoCo
Warp shares between worlds form a :class:`WorldGroup`; the fields in which their models differ
(found by comparing the compiled models, not from a list: body positions, orientations, masses and
inertias, geom sizes and positions, joint axes and ranges, actuator gears, and what MuJoCo derives
from them) become per-world arrays of one ``mujoco_warp.Model``. A robot whose structure matches no
group starts a new one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
from collections.abc import Iterator
from functools import cache
from typing import Any

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp
from coopt_mujoco.compile import CompiledRobot
from mujoco_warp._src import types as mjw_types
from mujoco_warp._src import warp_util

from coopt_core.errors import ConfigError
from coopt_mjwarp.device import view

IGNORED_FIELDS = frozenset({"bvh_aabb", "bvh_nodeid"})
"""Model fields that may differ between the worlds of a group although MuJoCo Warp shares them:
the bounding-volume hierarchies of bodies, read only by flex and mesh collisions, which robot
descriptions do not have."""


@cache
def _model_fields() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names of ``mujoco_warp.Model`` array fields: those that may be per world, and the shared ones."""
    batched, shared = [], []
    for f in dataclasses.fields(mjw_types.Model):
        if not warp_util.is_array_spec(f.type):
            continue
        (batched if getattr(f.type, "shape", ())[:1] == ("*",) else shared).append(f.name)
    return tuple(batched), tuple(shared)


def structure_key(model: mujoco.MjModel) -> str:
    """A digest equal for models that can be worlds of one MuJoCo Warp model (same shared fields)."""
    _, shared = _model_fields()
    h = hashlib.sha1()
    for name in shared:
        if name in IGNORED_FIELDS or not hasattr(model, name):
            continue
        a = np.ascontiguousarray(getattr(model, name))
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    for name in ("nq", "nv", "nu", "nbody", "ngeom", "nsensordata", "nhfielddata"):
        h.update(str(getattr(model, name)).encode())
    return h.hexdigest()


def per_world_fields(models: list[mujoco.MjModel]) -> list[str]:
    """The ``mujoco_warp.Model`` fields whose values differ between ``models`` (each becomes per world)."""
    batched, _ = _model_fields()
    first = models[0]
    return [name for name in batched if hasattr(first, name)
            and any(not np.array_equal(getattr(first, name), getattr(m, name)) for m in models[1:])]


class WorldGroup:
    """``nworld`` robots of one structure in one batched ``mujoco_warp`` model and data.

    Args:
        compiled: The robots' compiled MuJoCo models (one structure, see :func:`structure_key`).
        rows: Index of each robot in its batch.
        device: The Warp device.
        frame_skip: Physics steps per control step.
    """

    def __init__(self, compiled: list[CompiledRobot], rows: list[int], device: Any, frame_skip: int) -> None:
        self.compiled = compiled
        self.rows = list(rows)
        self.device = device
        self.frame_skip = int(frame_skip)
        n = len(compiled)
        models = [c.model for c in compiled]
        self.fields = per_world_fields(models)
        with wp.ScopedDevice(device):
            try:
                self.model = mjw.put_model(models[0], batch_sizes={f: n for f in self.fields})
            except (NotImplementedError, ValueError) as exc:
                raise ConfigError(
                    f"mjwarp: MuJoCo Warp cannot simulate robot '{compiled[0].robot.name}' ({exc}). Use +sim=mujoco, "
                    "which runs every scene coopt builds."
                ) from None
            for name in self.fields:
                self._set_per_world(name, np.stack([getattr(m, name) for m in models]))
            self.data = mjw.make_data(models[0], nworld=n)
        self._graph: Any = None
        c = compiled[0]
        self.torch_device = view(self.data.qpos).device
        self.qpos, self.qvel = view(self.data.qpos), view(self.data.qvel)
        self.ctrl, self.sens, self.time = view(self.data.ctrl), view(self.data.sensordata), view(self.data.time)
        self.qpos0 = torch.as_tensor(np.stack([m.qpos0 for m in models]), dtype=self.qpos.dtype,
                                     device=self.torch_device)
        self.index = c

    def _set_per_world(self, name: str, values: np.ndarray) -> None:
        arr = getattr(self.model, name)
        target = arr.numpy()
        converted = values.reshape(target.shape).astype(target.dtype)
        # put_model filled every world from the first model: the conversion must agree with it
        if not np.allclose(converted[0], target[0], rtol=1e-6, atol=1e-6, equal_nan=True):
            raise RuntimeError(f"mjwarp: field {name} converts differently from mujoco_warp.put_model")
        arr.assign(converted)

    @property
    def nworld(self) -> int:
        """Number of robots."""
        return len(self.compiled)

    @contextlib.contextmanager
    def _warp(self) -> Iterator[None]:
        """Run Warp work on the group's device, ordered after torch's pending work and before torch's next.

        Torch (the task math, action copies) and Warp use different CUDA streams; each waits for
        the other where they meet. On the CPU both run in order anyway.
        """
        with wp.ScopedDevice(self.device):
            if not self.device.is_cuda:
                yield
                return
            torch_stream = wp.stream_from_torch(torch.cuda.current_stream(self.torch_device))
            warp_stream = wp.get_stream(self.device)
            warp_stream.wait_stream(torch_stream)
            yield
            torch_stream.wait_stream(warp_stream)

    def step(self) -> None:
        """``frame_skip`` physics steps of every world (one CUDA graph launch on CUDA)."""
        with self._warp():
            if self._graph is not None:
                wp.capture_launch(self._graph)
                return
            for _ in range(self.frame_skip):
                mjw.step(self.model, self.data)
            if self.device.is_cuda:  # kernels are loaded now; record the next control steps (not run)
                with wp.ScopedCapture() as capture:
                    for _ in range(self.frame_skip):
                        mjw.step(self.model, self.data)
                self._graph = capture.graph

    def reset(self, local: torch.Tensor, qpos: torch.Tensor) -> None:
        """Put worlds ``local`` at rest in ``qpos`` (others keep their state and sensor values).

        Args:
            local: Indices of the worlds to reset (a long tensor on the group's device).
            qpos: Their positions ``(len(local), nq)``.
        """
        mask = torch.zeros(self.nworld, dtype=torch.bool, device=self.torch_device)
        mask[local] = True
        keep = self.sens.clone()
        with self._warp():
            mjw.reset_data(self.model, self.data, reset=wp.from_torch(mask))
        self.qpos[local] = qpos.to(self.qpos.dtype)
        with self._warp():
            mjw.forward(self.model, self.data)
        # forward recomputed every world's sensors; the others keep the values their last step left
        self.sens[~mask] = keep[~mask]
