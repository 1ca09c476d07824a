"""Nothing lost, nothing raw: refusal to overwrite a run, validated run-level values, honest evaluation of
unfinished runs, Ctrl-C, the run's log, atomic checkpoints.

Most checks call ``coopt`` in this process with the example plugin (fast); Ctrl-C needs a real process.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
import torch

from coopt_core import cli as coopt_cli
from coopt_core import registry as registry_module
from coopt_core.checkpoint import load_tensors, save_tensors
from coopt_core.config import compose_run_config
from coopt_core.runner import Run

SMOKE = ["+space=pendulum_arm", "budget=smoke", "progress=false", "threads=1"]
LONGER = "algorithm.total_steps=32000"  # five iterations of the smoke budget's 7,200 env steps


@pytest.fixture
def coopt(example_registry, monkeypatch, tmp_path, capsys):
    """Call ``coopt`` in this process, in ``tmp_path``, with the example plugin; return (code, stdout, stderr)."""
    monkeypatch.setattr(registry_module, "_REGISTRY", example_registry)
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.chdir(tmp_path)

    def run(*args: str) -> tuple[int, str, str]:
        code = coopt_cli.main(list(args))
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


def unfinished_run(registry, run_dir: Path) -> Path:
    """A run stopped after its first iteration (of five), with its checkpoint, as a killed run leaves it."""
    cfg = compose_run_config([*SMOKE, LONGER], registry)
    assert Run(cfg, run_dir, registry).execute(max_iterations=1) is None
    return run_dir


def files_of(run_dir: Path) -> dict[str, bytes]:
    return {p.relative_to(run_dir).as_posix(): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}


def assert_user_error(code: int, err: str, *fragments: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    for frag in fragments:
        assert frag in err, (frag, err)


# -- a directory that holds a run is refused ---------------------------------------------------------
def test_a_finished_run_is_refused_untouched_and_overwrite_replaces_it(coopt, tmp_path):
    code, _, err = coopt("run", *SMOKE, "hydra.run.dir=done")
    assert code == 0, err
    run = tmp_path / "done"
    (run / "eval.json").write_text("{}")
    before = files_of(run)
    code, _, err = coopt("run", *SMOKE, "seed=9", "hydra.run.dir=done")
    assert_user_error(code, err, "'done' already holds a finished run", "nothing was written",
                      "choose another directory", "overwrite=true", "coopt resume done")
    assert files_of(run) == before  # Hydra's .hydra/ files and the log too
    code, _, err = coopt("run", *SMOKE, "seed=9", "overwrite=true", "hydra.run.dir=done")
    assert code == 0, err
    assert json.loads((run / "summary.json").read_text())["seed"] == 9
    assert not (run / "eval.json").exists()  # nothing of the replaced run is left to be mistaken for the new one
    assert (run / "coopt.log").read_text().count("[coopt] coopt run ") == 1


def test_an_unfinished_run_is_refused_with_its_progress_and_resumes(coopt, example_registry, tmp_path):
    run = unfinished_run(example_registry, tmp_path / "part")
    code, _, err = coopt("run", *SMOKE, LONGER, "hydra.run.dir=part")
    assert_user_error(code, err, "'part' already holds an unfinished run",
                      "last checkpoint at iteration 1, 7,200 of 32,000 env steps", "To continue it: coopt resume part",
                      "overwrite=true")
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 1
    code, out, err = coopt("resume", "part")
    assert code == 0, err
    assert json.loads((run / "summary.json").read_text())["budget_used"]["iterations"] == 5


def test_a_run_directory_another_process_is_running_is_refused_untouched(coopt, example_registry, tmp_path):
    run = unfinished_run(example_registry, tmp_path / "sweep" / "0")  # also job 0 of a sweep into sweep/
    hold = "import sys, time\nfrom coopt_core.run_lock import run_lock\nwith run_lock(sys.argv[1]):\n" \
           "    print('held', flush=True)\n    time.sleep(120)\n"
    holder = subprocess.Popen([sys.executable, "-c", hold, str(run)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        before = files_of(run)
        for args in (("resume", "sweep/0"), ("run", *SMOKE, LONGER, "hydra.run.dir=sweep/0", "overwrite=true"),
                     ("run", "-m", *SMOKE, LONGER, "seed=0,1", "hydra/launcher=basic", "hydra.sweep.dir=sweep",
                      "overwrite=true")):
            code, _, err = coopt(*args)
            assert_user_error(code, err, "is in use", f"process {holder.pid} on", "Nothing of the run was changed")
            assert files_of(run) == before, args  # Hydra's files and the log too
    finally:
        holder.kill()
        holder.wait()
    code, _, err = coopt("resume", "sweep/0")  # the lock ended with its process
    assert code == 0, err


def test_a_sweep_into_a_directory_that_holds_runs_is_refused(coopt, tmp_path):
    sweep = ["run", "-m", *SMOKE, "seed=0,1", "hydra/launcher=basic", "hydra.sweep.dir=sweep"]
    code, _, err = coopt(*sweep)
    assert code == 0, err
    assert len(list((tmp_path / "sweep").glob("*/summary.json"))) == 2  # Hydra's .hydra/ is no run
    before = files_of(tmp_path / "sweep")
    code, _, err = coopt(*sweep)
    assert_user_error(code, err, "sweep directory 'sweep' already holds 2 run(s)", "hydra.sweep.dir=",
                      "overwrite=true")
    assert files_of(tmp_path / "sweep") == before


# -- run-level values are checked before a directory is made -----------------------------------------
@pytest.mark.parametrize(
    "setting, fragments",
    [
        ("seed=abc", ["seed='abc'", "a whole number >= 0"]),
        ("seed=-1", ["seed=-1", "a whole number >= 0"]),
        ("seed=1.5", ["seed=1.5", "a whole number >= 0"]),
        ("threads=abc", ["threads='abc'", "null (the free cores) or a whole number >= 1"]),
        ("threads=0", ["threads=0", "a whole number >= 1"]),
        ("checkpoint_every=-3", ["checkpoint_every=-3", "a whole number >= 1"]),
        ("top_k=0", ["top_k=0", "a whole number >= 1"]),
        ("progress=yes", ["progress='yes'", "true or false"]),
        ("overwrite=maybe", ["overwrite='maybe'", "true or false"]),
        ("render=often", ["render='often'", "true or false"]),
        ("keep_checkpoints=[2]", ["keep_checkpoints=[2]", "fractions of the budget in (0, 1]"]),
        ("ray.num_cpus=0", ["ray.num_cpus=0", "a number > 0"]),
        ("ray.channel=socket", ["ray.channel='socket'", "one of auto, direct, actor"]),
    ],
)
def test_a_bad_run_level_value_is_one_message_and_no_directory(coopt, tmp_path, setting, fragments):
    code, _, err = coopt("run", *SMOKE, setting)
    assert_user_error(code, err, "on the command line", *fragments)
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_a_bad_value_in_a_sweep_is_refused_before_the_sweep_starts(coopt, tmp_path):
    code, _, err = coopt("run", "-m", *SMOKE, "seed=0,-1", "hydra/launcher=basic")
    assert_user_error(code, err, "seed=-1 in the sweep", "a whole number >= 0")
    assert not (tmp_path / "multirun").exists()


def test_resume_names_a_bad_value_in_the_run_config(coopt, example_registry, tmp_path):
    run = unfinished_run(example_registry, tmp_path / "part")
    config = run / "config.yaml"
    config.write_text(config.read_text().replace("checkpoint_every: 1", "checkpoint_every: 0"))
    code, _, err = coopt("resume", "part")
    assert_user_error(code, err, "checkpoint_every=0", str(Path("part") / "config.yaml"))


# -- coopt eval of an unfinished run ----------------------------------------------------------------
def test_eval_of_an_unfinished_run_warns_and_every_eval_file_records_progress(coopt, example_registry, tmp_path):
    run = unfinished_run(example_registry, tmp_path / "part")
    code, _, err = coopt("eval", "part")
    assert code == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "'part' is unfinished (7,200 of 32,000 env steps; resume it first" in lines[0], err
    assert json.loads((run / "eval.json").read_text())["progress"] == {
        "done": 7200, "total": 32000, "unit": "env steps", "finished": False}
    code, out, err = coopt("resume", "part")
    assert code == 0, err
    assert "made before the run finished (run 'coopt eval' again): eval.json" in out
    code, _, err = coopt("eval", "part", "--seed", "3")
    assert code == 0 and "unfinished" not in err, err
    progress = json.loads((run / "eval_seed3.json").read_text())["progress"]
    assert progress["finished"] is True and progress["done"] >= progress["total"] == 32000


# -- Ctrl-C and SIGTERM ------------------------------------------------------------------------------
@pytest.mark.parametrize("signum, code, how",
                         [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated (SIGTERM)")],
                         ids=["ctrl-c", "sigterm"])
def test_ctrl_c_is_one_line_exit_130_and_the_run_resumes_to_the_uninterrupted_end(cli, example_registry, tmp_path,
                                                                                   signum, code, how):
    args = [*SMOKE, "algorithm.total_steps=64000"]
    proc = subprocess.Popen([sys.executable, "-m", "coopt_core", "run", *args, "hydra.run.dir=stopped"], cwd=cli.cwd,
                            env=cli.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as on a terminal
    run = cli.cwd / "stopped"
    deadline = time.time() + 120
    while not (run / "checkpoints" / "state.json").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=120)
    assert not (run / "summary.json").exists(), "the run finished before it could be interrupted"
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in out + err and not out.strip(), err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    reached = json.loads((run / "checkpoints" / "state.json").read_text())["iteration"]
    assert f"coopt: {how} at iteration {reached + 1} ({reached} done)" in lines[0], lines
    assert f"last checkpoint at iteration {reached}; continue with 'coopt resume {run}'" in lines[0], lines
    assert lines[0] in (run / "coopt.log").read_text()
    res = cli("resume", str(run))
    assert res.returncode == 0, res.stderr
    full = tmp_path / "full"
    assert Run(compose_run_config(args, example_registry), full, example_registry).execute() is not None

    def records(path: Path) -> list[dict]:
        recs = [json.loads(x) for x in (path / "metrics.jsonl").read_text().splitlines()]
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in recs]

    assert records(run) == records(full)
    a, b = (json.loads((p / "summary.json").read_text()) for p in (run, full))
    assert (a["best_score"], a["best_design"]) == (b["best_score"], b["best_design"])


# -- coopt.log ---------------------------------------------------------------------------------------
def test_coopt_log_holds_what_the_terminal_showed_and_the_warnings(coopt, tmp_path, monkeypatch):
    from coopt_pendulum_example.trainer import CrossEntropyTrainer

    setup = CrossEntropyTrainer._setup

    def noisy_setup(self, ctx):
        warnings.warn("cem: a warning during the run", UserWarning, stacklevel=1)
        setup(self, ctx)

    monkeypatch.setattr(CrossEntropyTrainer, "_setup", noisy_setup)
    code, out, err = coopt("run", *SMOKE, "hydra.run.dir=logged")
    assert code == 0, err
    log = (tmp_path / "logged" / "coopt.log").read_text()
    shown = [line for line in out.splitlines() if line.strip()]
    assert any(line.startswith("[coopt]   run directory:") for line in shown)
    assert all(line in log for line in shown), (shown, log)
    assert "UserWarning: cem: a warning during the run" in log
    code, out, err = coopt("resume", "logged")  # a resumed run's log follows the first part's
    assert code == 0, err
    resumed = (tmp_path / "logged" / "coopt.log").read_text()
    assert resumed.startswith(log) and "[coopt] coopt resume logged" in resumed
    assert all(line in resumed[len(log):] for line in out.splitlines() if line.strip())


# -- atomic checkpoints ------------------------------------------------------------------------------
def test_a_checkpoint_write_that_dies_half_way_leaves_the_previous_one(tmp_path, monkeypatch):
    import coopt_core.checkpoint as checkpoint

    path = tmp_path / "checkpoints" / "state.pt"
    save_tensors(path, {"iteration": 1, "x": torch.ones(3)})

    def crash(fd: int) -> None:
        raise OSError("the machine went down while writing")

    monkeypatch.setattr(checkpoint.os, "fsync", crash)
    with pytest.raises(Exception):  # noqa: B017, PT011 - whatever the failed write raises
        save_tensors(path, {"iteration": 2, "x": torch.zeros(3)})
    monkeypatch.undo()
    state = load_tensors(path)
    assert state["iteration"] == 1 and torch.equal(state["x"], torch.ones(3))
