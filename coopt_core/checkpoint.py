"""Safe checkpoint files: tensors through torch's ``weights_only`` loader, everything else as JSON.

A checkpoint downloaded from elsewhere cannot run code when loaded: :func:`load_tensors` refuses
anything but tensors, numbers, strings and containers of them.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (a crash leaves the old file or the new, never half)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically, pretty-printed."""
    atomic_write_bytes(path, (json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n").encode())


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu().tolist()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def to_jsonable(obj: Any) -> Any:
    """Convert numpy/torch values inside ``obj`` to plain JSON types."""
    return json.loads(json.dumps(obj, default=_json_default))


def save_tensors(path: str | Path, obj: Any) -> None:
    """``torch.save`` atomically; ``obj`` may hold tensors, numbers, strings, lists and dicts."""
    import io

    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_tensors(path: str | Path) -> Any:
    """Load a file written by :func:`save_tensors` with ``weights_only=True`` (no code runs)."""
    return torch.load(Path(path), map_location="cpu", weights_only=True)


def rng_state(np_rng: np.random.Generator, torch_gen: torch.Generator) -> dict[str, Any]:
    """Capture every random state a run uses (numpy generator, torch generator and globals, ``random``)."""
    return {
        "numpy": to_jsonable(np_rng.bit_generator.state),
        "torch_gen": torch_gen.get_state(),
        "torch_global": torch.get_rng_state(),
        "numpy_global": to_jsonable(np.random.get_state(legacy=False)),
        "python": to_jsonable(random.getstate()),
    }


def restore_rng_state(state: dict[str, Any], np_rng: np.random.Generator, torch_gen: torch.Generator) -> None:
    """Inverse of :func:`rng_state`."""
    np_rng.bit_generator.state = state["numpy"]
    torch_gen.set_state(state["torch_gen"])
    torch.set_rng_state(state["torch_global"])
    np.random.set_state(state["numpy_global"])
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
