"""Frames of a crawler episode (top and side views of the mesh nodes) and its pressure commands."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_frames(frames: list[np.ndarray], times: list[float], parts: list[tuple[int, int]], out: str | Path,
                 pressures: np.ndarray | None = None, title: str = "", video_speed: float = 2.0) -> list[Path]:
    """Write PNG frames (top view x-y, side view x-z), ``gait.mp4`` of them and ``gait.png`` with the
    pressure commands.

    Args:
        frames: Node positions ``(N, 3)`` per frame.
        times: Time of each frame (s).
        parts: ``(start, stop)`` node ranges of the parts (part 0 drawn as the disk).
        out: Output directory.
        pressures: ``(T, 3)`` commanded pressures per control period, for ``gait.png``.
        title: Figure title.
        video_speed: Playback speed of ``gait.mp4`` relative to real time (no video: 0).

    Returns:
        The written files.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    allx = np.vstack(frames)
    lo, hi = allx.min(axis=0) - 10, allx.max(axis=0) + 10
    written, images = [], []
    for k, (x, t) in enumerate(zip(frames, times)):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(8, 3.2), gridspec_kw={"width_ratios": [1, 1.4]})
        for i, (s, e) in enumerate(parts):
            c = "k" if i == 0 else f"C{i}"
            a1.scatter(x[s:e, 0], x[s:e, 1], s=1, c=c)
            a2.scatter(x[s:e, 0], x[s:e, 2], s=1, c=c)
        a1.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal", title="top (mm)")
        a2.set(xlim=(lo[0], hi[0]), ylim=(min(lo[2], -2), hi[2]), aspect="equal", title=f"side, t = {t:.1f} s")
        a2.axhline(0.0, color="0.5", lw=0.8)
        fig.suptitle(title, fontsize=9)
        fig.tight_layout()
        path = out / f"frame_{k:03d}.png"
        fig.savefig(path, dpi=90)
        if video_speed > 0:
            fig.canvas.draw()
            images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
        written.append(path)
    if len(images) > 1:
        from coopt_core.video import write_mp4

        period = (times[-1] - times[0]) / (len(times) - 1)
        written.append(write_mp4(images, out / "gait.mp4", fps=max(1, round(video_speed / max(period, 1e-9)))))
    if pressures is not None and len(pressures):
        fig, ax = plt.subplots(figsize=(6, 2.5))
        tt = np.arange(len(pressures) + 1)
        for r in range(pressures.shape[1]):
            ax.step(tt, np.r_[pressures[:, r], pressures[-1, r]], where="post", label=f"regulator {r + 1}")
        ax.set(xlabel="time (s)", ylabel="command (kPa)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "gait.png", dpi=110)
        plt.close(fig)
        written.append(out / "gait.png")
    return written
