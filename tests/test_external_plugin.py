"""The example third-party plugin, installed from its path into a fresh virtual environment."""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
from pathlib import Path

from tests.conftest import EXAMPLE, REPO


def test_example_plugin_installs_and_runs_through_the_cli(tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    # The heavy dependencies (torch, hydra, ...) come from this environment; the plugin itself and the
    # `coopt` script are installed into the fresh one.
    parent = sysconfig.get_paths()["purelib"]
    Path(site, "_parent_env.pth").write_text(f"import site; site.addsitedir({parent!r})\n")
    install = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps", "--no-build-isolation",
         "-e", str(REPO), str(EXAMPLE)],
        capture_output=True, text=True,
    )
    assert install.returncode == 0, install.stderr
    assert "coopt_pendulum_example" in "".join(p.name for p in Path(site).iterdir())
    work = tmp_path / "work"
    work.mkdir()
    res = subprocess.run([str(venv / "bin" / "coopt"), "run", "+space=pendulum_arm", "budget=smoke",
                          "hydra.run.dir=out"], cwd=work, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    summary = json.loads((work / "out" / "summary.json").read_text())
    assert summary["space"] == "pendulum_arm" and summary["trainer"] == "cem"
    assert "coopt-pendulum-example" in summary["versions"]
