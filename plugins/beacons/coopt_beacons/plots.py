"""Pictures: the error heatmap with beacons coloured by channel (figures 2.1 and 2.3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coopt_beacons.evaluation import Evaluation
from coopt_beacons.floorplan import FloorPlan


def channel_colors(channels: int) -> list[tuple[float, float, float, float]]:
    """One distinct colour per channel."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if channels <= 10 else "tab20" if channels <= 20 else "hsv"]
    return [cmap(i % cmap.N if channels <= 20 else i / channels) for i in range(channels)]


def plot_error_map(
    path: Path, plan: FloorPlan, evaluation: Evaluation, beacon_xy: np.ndarray, beacon_channels: np.ndarray,
    channels: int, title: str = "", vmax: float = 0.2,
) -> Path:
    """Draw the per-location RMSE over the test grid, the walls, and the beacons by channel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    width, height = plan.extent
    nx, ny = evaluation.grid_shape
    grid = evaluation.location_rmse.reshape(nx, ny).T
    fig, ax = plt.subplots(figsize=(7.5, 7.5 * height / width + 0.6))
    im = ax.imshow(grid, origin="lower", extent=(0, width, 0, height), cmap="viridis", vmin=0, vmax=vmax,
                   interpolation="nearest")
    for x1, y1, x2, y2 in plan.walls_map:
        ax.plot([x1, x2], [y1, y2], color="white", lw=1.6, solid_capstyle="butt")
    colors = channel_colors(channels)
    if len(beacon_xy):
        ax.scatter(beacon_xy[:, 0], beacon_xy[:, 1], c=[colors[c - 1] for c in beacon_channels], s=46,
                   edgecolors="black", linewidths=0.8, zorder=3)
    used = sorted(set(int(c) for c in beacon_channels))
    handles = [Line2D([], [], marker="o", ls="", color=colors[c - 1], markeredgecolor="black", label=f"ch {c}")
               for c in used]
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.22, 1.0), fontsize=8, frameon=False)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label="RMSE (map units)")
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
