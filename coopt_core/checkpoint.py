"""Safe checkpoint files: tensors through torch's ``weights_only`` loader, everything else as JSON.

A checkpoint downloaded from elsewhere cannot run code when loaded: :func:`load_tensors` refuses
anything but tensors, numbers, strings and containers of them, in coopt's words
(:class:`UnsafeCheckpointError`). A truncated or corrupt file is a :class:`CorruptCheckpointError`
that names the file and the earlier kept checkpoints (``at_<fraction>.pt``) that still load. A write
that fails (a full disk) removes its partial file and raises a :class:`FileWriteError` naming the
file and the run's last complete checkpoint.
"""

from __future__ import annotations

import errno
import json
import os
import pickle
import random
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from coopt_core.errors import ConfigError, CooptError

KEPT_PATTERN = re.compile(r"^at_(\d+(?:\.\d+)?(?:e-?\d+)?)\.pt$")
"""Names of the kept checkpoints (``keep_checkpoints``) next to ``state.pt``."""
_UNSAFE_GLOBAL = re.compile(r"Unsupported global: GLOBAL (\S+)")
_NO_SPACE = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


class CorruptCheckpointError(ConfigError):
    """A checkpoint that is truncated, damaged or not a checkpoint at all."""


class UnsafeCheckpointError(ConfigError, pickle.UnpicklingError):
    """A checkpoint holding a pickled object whose loading could run code; refused before anything runs."""


class FileWriteError(CooptError):
    """A run file that could not be written (a full disk, a read-only directory); the old file is intact."""


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (a crash leaves the old file or the new, never half).

    Raises:
        FileWriteError: When the write fails (e.g. no space left on device): the partial ``.tmp``
            file is removed, the old file is left as it was, and the message names the file and
            the run's last complete checkpoint.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        removed = False
        try:
            tmp.unlink()
            removed = True
        except OSError:
            pass
        raise FileWriteError(write_failure_message(path, exc, tmp if removed else None)) from None


def write_failure_message(path: Path, exc: OSError, removed: Path | None = None) -> str:
    """One paragraph on a failed write of ``path``: why, what was cleaned up, what is intact, what to do.

    Args:
        path: The file that could not be written.
        exc: The error of the write.
        removed: The partial file that was removed, if any.
    """
    why = exc.strerror or str(exc)
    msg = f"Could not write '{path}': {why[:1].lower() + why[1:]}" + (f" (errno {exc.errno})." if exc.errno else ".")
    if removed is not None:
        msg += f" The partial file '{removed}' was removed."
    no_space = exc.errno in _NO_SPACE
    when = "once there is space" if no_space else f"once '{path.parent}' can be written"
    run = _run_dir_of(path)
    if run is None:
        return msg + f" Run the command again {when}."
    state = run / "checkpoints" / "state.pt"
    iteration = _checkpoint_iteration(state)
    if iteration is not None:
        return msg + (f" The last complete checkpoint, '{state}' (iteration {iteration}), is intact; "
                      f"'coopt resume {run}' continues from it {when}.")
    if state.exists():
        return msg + f" '{state}' could not be read back either; {when}, start the run again."
    return msg + f" No checkpoint had been written yet; start the run again {when}."


def _run_dir_of(path: Path) -> Path | None:
    """The run directory (holding ``config.yaml``) that ``path`` lies in, directly or one level down."""
    for candidate in (path.parent, path.parent.parent):
        if (candidate / "config.yaml").is_file():
            return candidate
    return None


def _checkpoint_iteration(path: Path) -> int | None:
    """The iteration a complete run checkpoint was written at, or None if there is none."""
    if not path.is_file():
        return None
    try:
        state = load_tensors(path)
        return int(state["iteration"])
    except Exception:  # noqa: BLE001 - only a hint for a message
        return None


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
    """Load a file written by :func:`save_tensors` with ``weights_only=True`` (no code runs).

    Raises:
        UnsafeCheckpointError: For a file holding a pickled object other than tensors, numbers,
            strings and containers of them (nothing in the file runs).
        CorruptCheckpointError: For a missing, truncated or damaged file; the message names the
            earlier kept checkpoints next to it that still load.
    """
    path = Path(path)
    try:
        _check_archive(path)
        return torch.load(path, map_location="cpu", weights_only=True)
    except CorruptCheckpointError:
        raise
    except FileNotFoundError:
        raise CorruptCheckpointError(f"Checkpoint '{path}' does not exist.{kept_hint(path)}") from None
    except PermissionError:
        raise CorruptCheckpointError(f"Checkpoint '{path}' cannot be read: permission denied. Make it readable "
                                     "(chmod u+r) and run the command again.") from None
    except pickle.UnpicklingError as exc:
        unsafe = _UNSAFE_GLOBAL.search(str(exc))
        name = unsafe.group(1) if unsafe else ""
        if re.fullmatch(r"[A-Za-z_][\w.]*", name):
            raise UnsafeCheckpointError(
                f"Checkpoint '{path}' holds a pickled object of type '{name}', and loading it could run "
                "code; coopt loads only tensors, numbers, strings and lists and dicts of them, so it refused "
                "the file and nothing in it ran. coopt never writes such objects into a checkpoint: this file "
                f"was written by other code or altered. Use a checkpoint written by coopt.{kept_hint(path)}"
            ) from None
        raise CorruptCheckpointError(_corrupt_message(path, exc)) from None
    except Exception as exc:  # noqa: BLE001 - torch reports damage as RuntimeError, EOFError, OSError, ...
        raise CorruptCheckpointError(_corrupt_message(path, exc)) from None


def _check_archive(path: Path) -> None:
    """Verify the checksum of every member of a checkpoint's zip archive (torch itself does not).

    A flipped bit in a tensor would otherwise load as a wrong number. Files that are not zip
    archives (torch's legacy format) are left to ``torch.load``.
    """
    with open(path, "rb") as fh:
        if fh.read(4) != b"PK\x03\x04":
            return
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except Exception as exc:  # noqa: BLE001 - zipfile reports damage as BadZipFile, EOFError, ...
        raise CorruptCheckpointError(_corrupt_message(path, exc)) from None
    if bad is not None:
        raise CorruptCheckpointError(_corrupt_message(path, f"the data of '{bad}' fails its checksum"))


def load_run_state(path: str | Path) -> dict[str, Any]:
    """Load a run checkpoint (``checkpoints/state.pt``) and check it holds what the runner saves.

    Raises:
        UnsafeCheckpointError: As :func:`load_tensors`.
        CorruptCheckpointError: As :func:`load_tensors`, or for a file that is not a run checkpoint.
    """
    path = Path(path)
    state = load_tensors(path)
    keys = ("iteration", "wall_time", "algorithm", "rng")
    missing = [k for k in keys if k not in state] if isinstance(state, dict) else list(keys)
    if missing:
        raise CorruptCheckpointError(
            f"'{path}' loads but is not a run checkpoint: it lacks {', '.join(repr(k) for k in missing)}."
            f"{kept_hint(path)}"
        )
    return state


def _corrupt_message(path: Path, exc: BaseException | str) -> str:
    size = path.stat().st_size if path.is_file() else 0
    if size == 0:
        why = "it is empty"
    elif isinstance(exc, str):
        why = exc
    else:
        detail = str(exc).split("\n")[0].replace("PytorchStreamReader ", "").split(". ")[0].strip().rstrip(".")
        why = f"{type(exc).__name__}: {detail[:120]}" if detail else type(exc).__name__
    return f"Checkpoint '{path}' is truncated or corrupt ({size:,} bytes; {why}).{kept_hint(path)}"


def kept_checkpoints_beside(path: Path) -> list[Path]:
    """The kept checkpoints (``at_<fraction>.pt``) next to ``path`` that load, latest first."""
    found = []
    for p in path.parent.glob("at_*.pt") if path.parent.is_dir() else ():
        m = KEPT_PATTERN.match(p.name)
        if m and p.resolve() != path.resolve():
            found.append((float(m.group(1)), p))
    usable = []
    for _, p in sorted(found, reverse=True):
        try:
            torch.load(p, map_location="cpu", weights_only=True)
        except Exception:  # noqa: BLE001 - a damaged kept copy is simply not offered
            continue
        usable.append(p)
    return usable


def kept_hint(path: Path) -> str:
    """The sentence after a bad checkpoint's message: which kept checkpoint to use instead, if any."""
    kept = kept_checkpoints_beside(path)
    if not kept:
        return (" No earlier kept checkpoint (keep_checkpoints) is there to fall back on; start the run "
                "again with 'coopt run'.")
    names = ", ".join(p.name for p in kept)
    return (f" Earlier kept checkpoints that load: {names}. To continue from the latest, copy it over "
            f"'{path.name}' (cp '{kept[0]}' '{path}') and run the command again.")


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
