"""Shared fixtures: run the real CLI in subprocesses with the example plugin on the path."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "coopt-pendulum-example"


def make_dist_info(root: Path, name: str, entry_points: dict[str, str]) -> None:
    """Make ``root`` look like an installed distribution exposing ``coopt`` entry points."""
    info = root / f"{name.replace('-', '_')}-0.0.0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.0.0\n")
    lines = "\n".join(f"{k} = {v}" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[coopt]\n{lines}\n")


@pytest.fixture
def plugin_path(tmp_path: Path) -> Path:
    """A directory on PYTHONPATH that registers the example plugin through entry-point metadata."""
    root = tmp_path / "site"
    make_dist_info(root, "coopt-pendulum-example-dev", {"pendulum_example": "coopt_pendulum_example.plugin"})
    return root


class CLI:
    """Runs ``coopt`` in a subprocess with a controlled plugin path."""

    def __init__(self, site: Path, cwd: Path) -> None:
        self.site, self.cwd = site, cwd
        self.env = dict(os.environ)
        paths = [str(site), str(EXAMPLE), self.env.get("PYTHONPATH", "")]
        self.env["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
        self.env["OMP_NUM_THREADS"] = "1"
        self.env["HYDRA_FULL_ERROR"] = "0"

    def __call__(self, *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "coopt_core", *args], cwd=self.cwd, env=self.env,
                              capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def cli(plugin_path: Path, tmp_path: Path) -> CLI:
    work = tmp_path / "work"
    work.mkdir()
    return CLI(plugin_path, work)


@pytest.fixture
def example_registry(monkeypatch: pytest.MonkeyPatch):
    """A registry with the example plugin registered directly (no entry points needed)."""
    monkeypatch.syspath_prepend(str(EXAMPLE))
    import coopt_pendulum_example.plugin as plugin

    from coopt_core.registry import Registry

    return Registry(plugins=[plugin], load_entry_points=False)
