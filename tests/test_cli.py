"""The real `coopt` command line, in subprocesses, with the example plugin."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SMOKE = ["+space=pendulum_arm", "budget=smoke", "progress=false"]



def only_run_dir(root: Path) -> Path:
    dirs = [p.parent for p in root.rglob("config.yaml") if ".hydra" not in p.parts]
    assert len(dirs) == 1, dirs
    return dirs[0]


def assert_user_error(res: subprocess.CompletedProcess, *fragments: str) -> None:
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr + res.stdout, res.stderr
    for frag in fragments:
        assert frag in res.stderr, (frag, res.stderr)


def test_list_shows_components_plugins_and_descriptions(cli):
    res = cli("list")
    assert res.returncode == 0, res.stderr
    assert "pendulum_arm" in res.stdout and "pendulum_example" in res.stdout
    assert "Joint design and control optimization" in res.stdout


def test_smoke_run_writes_run_directory(cli):
    res = cli("run", *SMOKE)
    assert res.returncode == 0, res.stderr
    run = only_run_dir(cli.cwd / "runs")
    summary = json.loads((run / "summary.json").read_text())
    assert summary["space"] == "pendulum_arm" and summary["sim"] == "pendulum"  # +sim= inferred
    assert summary["trainer"] == "cem" and summary["distribution"] == "squashed_gaussian"
    assert summary["seed"] == 0 and summary["budget"] == "smoke" and "torch" in summary["versions"]
    assert set(summary["best_design"]) == {"length", "mass"}
    for rel in ("config.yaml", "metrics.jsonl", "checkpoints/state.pt", "designs/best.json", "designs/top_k.json",
                "plots/metrics.png"):
        assert (run / rel).exists(), rel
    saved = (run / "config.yaml").read_text()
    assert "threads: null" not in saved and "threads: " in saved  # the thread count used is recorded
    record = json.loads((run / "metrics.jsonl").read_text().splitlines()[0])
    assert {"iteration", "env_steps", "wall_time", "entropy"} <= set(record)
    assert str(run) in res.stdout


def test_info_describes_a_space(cli):
    res = cli("info", "space", "pendulum_arm")
    assert res.returncode == 0, res.stderr
    assert "kind: pendulum" in res.stdout and "max_length: 1.5" in res.stdout
    assert '"length": 1.0' in res.stdout
    assert_user_error(cli("info", "space", "pendulum"), "Unknown design space 'pendulum'", "pendulum_arm")


def test_user_error_in_a_real_process_has_exit_code_2_and_no_traceback(cli):
    assert_user_error(cli("run", "+space=pendulum_armm"), "Did you mean 'pendulum_arm'?")
    assert_user_error(cli("run", "+space=pendulum_arm", "budget=smoke", "trainer.population=many"),
                      "must be int")  # raised after Hydra composed the config
    runs = cli.cwd / "runs"
    assert not (runs.exists() and list(runs.rglob(".hydra")))  # the failed start left no empty run behind


def test_unknown_command(cli):
    assert_user_error(cli("rn"), "Unknown command 'rn'", "Did you mean 'run'?")


def test_resume_ends_where_uninterrupted_run_ends(cli, tmp_path):
    args = ["run", *SMOKE, "algorithm.total_steps=32000", "checkpoint_every=1"]
    full = cli(*args, "hydra.run.dir=full")
    assert full.returncode == 0, full.stderr
    # Start the same run and kill it hard after its second checkpoint.
    proc = subprocess.Popen([sys.executable, "-m", "coopt_core", *args, "hydra.run.dir=killed"], cwd=cli.cwd,
                            env=cli.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    state = cli.cwd / "killed" / "checkpoints" / "state.json"
    deadline = time.time() + 120
    while time.time() < deadline:
        if state.exists() and json.loads(state.read_text())["iteration"] >= 2:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (cli.cwd / "killed" / "summary.json").exists(), "run finished before it could be killed"
    # as on another machine: the directory alone, moved, resumed from elsewhere
    moved = tmp_path / "elsewhere" / "killed"
    moved.parent.mkdir()
    shutil.move(str(cli.cwd / "killed"), moved)
    res = subprocess.run([sys.executable, "-m", "coopt_core", "resume", str(moved)], cwd=moved.parent,
                         env=cli.env, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr
    shutil.move(str(moved), cli.cwd / "killed")

    def strip(run: str) -> list[dict]:
        recs = [json.loads(x) for x in (cli.cwd / run / "metrics.jsonl").read_text().splitlines()]
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in recs]

    assert strip("killed") == strip("full")
    a = json.loads((cli.cwd / "full" / "summary.json").read_text())
    b = json.loads((cli.cwd / "killed" / "summary.json").read_text())
    assert a["best_score"] == b["best_score"] and a["best_design"] == b["best_design"]


def test_sweep_then_compare_then_eval_and_report(cli):
    res = cli("run", "-m", *SMOKE, "seed=0,1", "hydra.sweep.dir=sweep")
    assert res.returncode == 0, res.stderr
    runs = sorted(p.parent for p in (cli.cwd / "sweep").rglob("summary.json"))
    assert len(runs) == 2
    res = cli("compare", str(cli.cwd / "sweep"))
    assert res.returncode == 0, res.stderr
    assert "| pendulum_arm |" in res.stdout and "0,1" in res.stdout
    for name in ("compare.csv", "compare.md", "compare.png"):
        assert (cli.cwd / "sweep" / name).exists()
    ev = cli("eval", str(runs[0]))
    assert ev.returncode == 0, ev.stderr
    assert json.loads((runs[0] / "eval.json").read_text())["score_name"] == "return"
    ev = cli("eval", str(runs[0]), "--seed", "7", "--episodes", "2")
    assert ev.returncode == 0, ev.stderr
    fresh = json.loads((runs[0] / "eval_seed7_episodes2.json").read_text())
    assert (fresh["seed"], fresh["episodes"]) == (7, 2) and (runs[0] / "eval.json").exists()
    config_before = (runs[0] / "config.yaml").read_text()
    ev = cli("eval", str(runs[0]), "sim.max_torque=0.5")
    assert ev.returncode == 0, ev.stderr
    weak = json.loads((runs[0] / "eval_sim.max_torque=0.5.json").read_text())
    assert weak["overrides"] == ["sim.max_torque=0.5"]
    # a quarter of the trained torque cannot swing the arm as high: the change reached the simulator
    assert weak["best_score"] < json.loads((runs[0] / "eval.json").read_text())["best_score"]
    assert (runs[0] / "config.yaml").read_text() == config_before
    assert_user_error(cli("eval", str(runs[0]), "sim.max_torqe=0.5"), "no key 'sim.max_torqe'",
                      "Did you mean 'max_torque'?")
    assert_user_error(cli("eval", str(runs[0]), "algorithm.iterations=3"), "cannot change 'algorithm.iterations'")
    assert_user_error(cli("eval", str(runs[0]), "--episodes", "0"), "episodes must be >= 1; got 0")
    assert_user_error(cli("eval", str(runs[0]), "--seed", "-1"), "seed must be >= 0; got -1")
    (runs[0] / "plots" / "metrics.png").unlink()
    rep = cli("report", str(runs[0]))
    assert rep.returncode == 0, rep.stderr
    assert (runs[0] / "plots" / "metrics.png").exists()


def test_eval_of_missing_dir_is_user_error(cli):
    assert_user_error(cli("eval", "nowhere"), "does not exist")
    assert_user_error(cli("compare", "nowhere"), "does not exist")


def test_no_space_runs_the_default_experiment(cli):
    from coopt_core.registry import Registry

    if "beacon_grid" not in Registry().names("space"):
        pytest.skip("the beacons plugin is not installed")
    res = cli("run", "budget=smoke", "progress=false", "hydra.run.dir=default")
    assert res.returncode == 0, res.stderr
    summary = json.loads((cli.cwd / "default" / "summary.json").read_text())
    assert summary["space"] == "beacon_grid" and summary["sim"] == "rf_propagation"
    assert "rmse" in res.stdout.lower()


def test_help_lists_groups_from_plugins(cli):
    res = cli("run", "--help")
    assert res.returncode == 0, res.stderr
    assert "space: " in res.stdout and "pendulum_arm" in res.stdout and "budget: default, paper, smoke" in res.stdout
