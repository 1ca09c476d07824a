"""MP4 videos from RGB frames, for the pictures of any plugin (engines render, this encodes)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from coopt_core.errors import CooptError


def write_mp4(frames: Sequence[np.ndarray], path: str | Path, fps: int = 30) -> Path:
    """Encode RGB frames as an H.264 MP4 with imageio-ffmpeg's bundled ffmpeg.

    Args:
        frames: ``(H, W, 3)`` (or RGBA) uint8 images, all the same size; odd sizes are cropped by a pixel.
        path: The ``.mp4`` file to write.
        fps: Frames per second of playback.

    Returns:
        The path written.
    """
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise CooptError("Writing a video needs the imageio-ffmpeg package: pip install imageio-ffmpeg") from exc
    if not len(frames):
        raise ValueError("write_mp4 needs at least one frame")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = frames[0].shape[:2]
    # H.264 wants even sizes
    h2, w2 = h - h % 2, w - w % 2
    writer = imageio_ffmpeg.write_frames(str(path), (w2, h2), fps=fps, macro_block_size=1, quality=7)
    writer.send(None)
    for f in frames:
        writer.send(np.ascontiguousarray(f[:h2, :w2, :3], dtype=np.uint8))
    writer.close()
    return path
