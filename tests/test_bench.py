"""``coopt bench``: a tiny suite runs and writes its leaderboard, a second invocation skips its finished
runs, a killed run is resumed, unequal budgets are refused, malformed suites are user errors; and the
built-in smoke suite on one space."""

from __future__ import annotations

import csv
import importlib.metadata
import json
import shutil
import time
from pathlib import Path

import pytest

TINY = """\
description: Two fast methods on the pendulum arm.
budget: smoke
seeds: [0, 1]
overrides: [threads=1, progress=false, checkpoint_every=1]
evaluation: {seed: 1000, episodes: 2}
columns: [distribution_entropy, budget_used.iterations]
methods:
  coopt: {algorithm: coopt, overrides: [algorithm.total_steps=1024, algorithm.steps_per_iter=512]}
  default_design: {algorithm: fixed_design, overrides: [algorithm.total_steps=1024, algorithm.steps_per_iter=512]}
spaces:
  pendulum_arm: {}
"""


def _run_dirs(out: Path) -> set[Path]:
    return {p.parent for p in out.rglob("coopt.log")}


def _summaries(out: Path) -> dict[Path, tuple[float, dict]]:
    return {p.parent: (p.stat().st_mtime, json.loads(p.read_text())) for p in out.rglob("summary.json")
            if ".multirun" not in p.parts}


@pytest.fixture
def tiny(cli):
    """The tiny suite, run once: ``(cli, suite file, output directory, first result)``; only the example
    plugin is loaded (each process starts faster)."""
    cli.env["COOPT_DISABLE_PLUGINS"] = ",".join(
        ep.name for ep in importlib.metadata.entry_points(group="coopt") if ep.name != "pendulum_example")
    (cli.cwd / "tiny.yaml").write_text(TINY)
    out = cli.cwd / "out"
    res = cli("bench", "tiny.yaml", "--out", str(out), timeout=400)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return cli, cli.cwd / "tiny.yaml", out, res


def test_a_suite_runs_skips_resumes_filters_and_refuses_unequal_budgets(tiny) -> None:
    cli, suite, out, _ = tiny
    runs = {out / "pendulum_arm" / m / f"seed{s}" for m in ("coopt", "default_design") for s in (0, 1)}
    assert _run_dirs(out) == runs
    for run in runs:
        fresh = json.loads((run / "eval_seed1000_episodes2.json").read_text())
        assert fresh["progress"]["finished"] and isinstance(fresh["best_score"], float)
    board = list(csv.DictReader((out / "leaderboard.csv").open()))
    assert {r["method"] for r in board} == {"coopt", "default_design"} and {r["runs"] for r in board} == {"2"}
    for row in board:  # the mean is the mean of the seeds' scores
        scores = [float(x) for x in row["scores"].split(";")]
        assert float(row["mean"]) == pytest.approx(sum(scores) / 2, rel=1e-6)
        assert row["fresh_mean"] and row["wall_time_s"] and row["budget_unit"] == "env steps"
    from coopt_core.bench.results import _lookup

    assert _lookup({"knn": {"fail_0.1": 0.5, "k": 20}}, "knn.fail_0.1".split(".")) == 0.5
    by_method = {r["method"]: r for r in board}  # the suite's columns: summary keys, mean ± std over seeds
    assert float(by_method["coopt"]["budget_used.iterations_mean"]) == 1.0  # one CEM generation
    assert by_method["coopt"]["distribution_entropy_mean"]
    assert not by_method["default_design"]["distribution_entropy_mean"]
    assert {r["budget_used.iterations"] for r in csv.DictReader((out / "runs.csv").open())} == {"1.0"}
    ranks = list(csv.DictReader((out / "ranks.csv").open()))
    assert sorted(r["pendulum_arm"] for r in ranks) == ["1", "2"]
    md = (out / "leaderboard.md").read_text()
    assert "## pendulum_arm" in md and "Unequal budgets" not in md and "(s1)" in md
    assert "| distribution_entropy mean ± std | budget_used.iterations mean ± std |" in md
    curves = out / "curves_pendulum_arm.png"
    assert curves.stat().st_size > 5000 and (out / "pendulum_arm" / "compare.md").exists()

    # A second invocation starts nothing: no new run directory, no summary written again.
    before = _summaries(out)
    start = time.perf_counter()
    again = cli("bench", str(suite), "--out", str(out))
    assert again.returncode == 0, again.stderr[-3000:]
    assert "new run" not in again.stdout and "resuming" not in again.stdout and "4 of 4 run(s)" in again.stdout
    assert _run_dirs(out) == runs and _summaries(out) == before
    print(f"second invocation: {time.perf_counter() - start:.1f} s")

    # A killed run (its summary.json gone after the last checkpoint) is resumed, to the same result.
    killed = out / "pendulum_arm" / "coopt" / "seed1"
    (killed / "summary.json").unlink()
    (killed / "eval_seed1000_episodes2.json").unlink()
    res = cli("bench", str(suite), "--out", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    assert "resuming pendulum_arm/coopt/seed1" in res.stdout and "new run" not in res.stdout
    assert "coopt resume" in (killed / "coopt.log").read_text()
    after = _summaries(out)
    assert after[killed][1]["best_score"] == before[killed][1]["best_score"]
    assert all(after[r][0] == before[r][0] for r in runs - {killed})
    assert (killed / "eval_seed1000_episodes2.json").exists()

    # --only keeps some runs; --dry-run lists them with their state; a launcher on the command line
    # runs the new ones.
    missing = out / "pendulum_arm" / "default_design" / "seed1"
    shutil.rmtree(missing)
    res = cli("bench", str(suite), "--out", str(out), "--report")  # the finished runs' leaderboard; no run
    assert res.returncode == 0 and "3 of 4 run(s) finished" in res.stdout, res.stderr[-3000:]
    board = {r["method"]: r for r in csv.DictReader((out / "leaderboard.csv").open())}
    assert board["default_design"]["runs"] == "1" and board["coopt"]["runs"] == "2" and not missing.exists()
    args = ["bench", str(suite), "--out", str(out), "--only", "method=default*", "hydra/launcher=basic"]
    res = cli(*args, "--dry-run")
    assert res.returncode == 0, res.stderr[-3000:]
    lines = [x for x in res.stdout.splitlines() if x.startswith("[")]
    assert len(lines) == 2 and lines[0].startswith("[finished] coopt run") and lines[1].startswith("[new]"), lines
    assert "+algorithm=fixed_design" in lines[1] and "seed=1" in lines[1] and "hydra/launcher=basic" in lines[1]
    assert not missing.exists()
    res = cli(*args)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (missing / "summary.json").exists() and (missing / "eval_seed1000_episodes2.json").exists()
    assert "BasicLauncher" in (out / ".multirun" / "pendulum_arm" / "default_design" / "multirun.yaml").read_text()
    res = cli("bench", str(suite), "--out", str(out), "--dry-run", "--only", "method=nothing")
    assert res.returncode == 2 and "keeps none of the suite's runs" in res.stderr

    # Unequal budgets are refused (exit 2), with the leaderboard written and flagged.
    summary = out / "pendulum_arm" / "default_design" / "seed0" / "summary.json"
    data = json.loads(summary.read_text())
    data["budget_used"]["done"] *= 2
    summary.write_text(json.dumps(data))
    res = cli("bench", str(suite), "--out", str(out))
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr[-3000:]
    assert "did not use the same budget" in res.stderr and "default_design seed 0" in res.stderr
    assert "Unequal budgets" in (out / "leaderboard.md").read_text()


BAD_SUITES = {
    "yaml": ("methods:\n  coopt: {algorithm: coopt\nspaces: {}\n", ["line 3"]),
    "key": ("budget: smoke\nmethod: {}\nspaces: {}\n", ["unknown key 'method'", "Did you mean 'methods'?"]),
    "algorithm": ("methods:\n  a: {algorithm: copt}\nspaces:\n  hopper: {}\n",
                  ["methods.a.algorithm", "Unknown algorithm 'copt'", "Did you mean 'coopt'?"]),
    "method key": ("methods:\n  a: {algorithm: coopt, overides: []}\nspaces:\n  hopper: {}\n",
                   ["methods.a", "Did you mean 'overrides'?"]),
    "method name": ("methods:\n  coopt: {algorithm: coopt}\nspaces:\n  hopper: {methods: [copt]}\n",
                    ["spaces.hopper.methods", "unknown method 'copt'", "Did you mean 'coopt'?"]),
    "budget": ("budget: smok\nmethods:\n  a: {algorithm: coopt}\nspaces:\n  hopper: {}\n",
               ["Unknown budget", "Did you mean 'smoke'?"]),
    "seed key": ("methods:\n  a: {algorithm: coopt, overrides: [seed=3]}\nspaces:\n  hopper: {}\n",
                 ["'seed=3' sets 'seed'"]),
    "seeds": ("seeds: [0, -1]\nmethods:\n  a: {algorithm: coopt}\nspaces:\n  hopper: {}\n", ["seeds", "-1"]),
    "columns": ("columns: knn.rmse\nmethods:\n  a: {algorithm: coopt}\nspaces:\n  hopper: {}\n",
                ["columns: expected a list of summary.json keys"]),
}


@pytest.mark.parametrize("case", sorted(BAD_SUITES))
def test_a_malformed_suite_is_a_user_error(case, tmp_path, capsys) -> None:
    from coopt_core.cli import main

    text, expected = BAD_SUITES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["bench", str(path), "--dry-run", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "Traceback" not in err, err
    for fragment in expected:
        assert fragment in err, err
    assert not (tmp_path / "out").exists()


def test_an_unknown_suite_name_is_a_user_error(capsys) -> None:
    from coopt_core.cli import main

    assert main(["bench", "smok"]) == 2
    assert "Did you mean 'smoke'?" in capsys.readouterr().err


def test_the_built_in_suites_are_valid() -> None:
    from coopt_core.bench.runs import plan_runs
    from coopt_core.bench.suite import load_suite, named_suites
    from coopt_core.registry import get_registry

    registry = get_registry()
    suites = named_suites()
    assert {"smoke", "thesis-cpu", "hopper", "hopper-1m", "nlimb-flat", "crawler"} <= set(suites)
    for name in sorted(set(suites) - {"smoke"}):
        suite = load_suite(name, registry)
        runs = plan_runs(suite, Path("out"))
        assert runs and all(r.run_dir.name == f"seed{r.seed}" for r in runs)
    thesis = load_suite("thesis-cpu", registry)
    assert {"walker", "ant", "walker_incline", "hexapod_gaps", "hexapod_walls", "beacons_map1", "crawler"} == set(
        thesis.spaces)
    assert thesis.seeds_of("coopt") == (0, 1, 2) and thesis.seeds_of("cmaes") == (0,)


def test_the_smoke_suite_runs_on_the_hopper(cli) -> None:
    """The CI part of the smoke suite: every applicable algorithm on the Hopper at budget=smoke
    (the whole suite: docs/bench.md)."""
    start = time.perf_counter()
    res = cli("bench", "smoke", "--only", "space=hopper", "--out", "smoke", timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    board = list(csv.DictReader((cli.cwd / "smoke" / "leaderboard.csv").open()))
    assert {r["method"] for r in board} >= {"coopt", "fixed_design", "random_search", "cmaes", "bayesopt"}
    print(f"smoke suite, hopper: {time.perf_counter() - start:.1f} s")


def test_parts_of_a_suite_run_at_once_into_one_folder(cli) -> None:
    """Two ``--only`` parts at once (one per core, or per machine on a shared file system) fill one
    output folder; ``--report`` then ranks every finished run."""
    import subprocess
    import sys

    cli.env["COOPT_DISABLE_PLUGINS"] = ",".join(
        ep.name for ep in importlib.metadata.entry_points(group="coopt") if ep.name != "pendulum_example")
    (cli.cwd / "tiny.yaml").write_text(TINY)
    parts = [subprocess.Popen([sys.executable, "-m", "coopt_core", "bench", "tiny.yaml", "--out", "out", "--only",
                               f"seed={seed}"], cwd=cli.cwd, env=cli.env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for seed in (0, 1)]
    for part in parts:
        stdout, stderr = part.communicate(timeout=400)
        assert part.returncode == 0 and "2 of 2 run(s) finished" in stdout, stdout[-2000:] + stderr[-2000:]
    res = cli("bench", "tiny.yaml", "--out", "out", "--report")
    assert res.returncode == 0 and "4 of 4 run(s) finished" in res.stdout, res.stdout[-2000:] + res.stderr[-2000:]
    board = list(csv.DictReader((cli.cwd / "out" / "leaderboard.csv").open()))
    assert {r["method"]: r["runs"] for r in board} == {"coopt": "2", "default_design": "2"}


def test_a_plugin_ships_a_suite_in_its_config_directory(cli) -> None:
    """The example plugin's ``conf/bench_suites/pendulum.yaml`` is a named suite, and a suite name two
    places use is refused naming both files."""
    from coopt_core.bench.suite import load_suite, named_suites
    from coopt_core.errors import ConfigError
    from coopt_core.registry import get_registry

    registry = get_registry()
    suites = named_suites(registry)
    assert suites["pendulum"].parent.parent.name == "conf" and "smoke" in suites
    suite = load_suite("pendulum", registry)
    assert set(suite.methods) == {"coopt", "default_design", "random_designs"} and suite.seeds == (0, 1, 2)
    res = cli("bench", "pendulum", "--dry-run", "--only", "method=coopt", timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "3 run(s) of suite 'pendulum'" in res.stdout and "+space=pendulum_arm" in res.stdout

    class Clash:
        def config_dirs(self) -> list[str]:
            return [*registry.config_dirs(), f"file://{cli.cwd}"]

    (cli.cwd / "bench_suites").mkdir()
    (cli.cwd / "bench_suites" / "smoke.yaml").write_text("description: mine\n")
    with pytest.raises(ConfigError, match="Two benchmark suites are named 'smoke'") as err:
        named_suites(Clash())  # type: ignore[arg-type]
    assert str(cli.cwd / "bench_suites" / "smoke.yaml") in str(err.value)


APPLICABLE_WITH_OVERRIDES = """\
methods: applicable
spaces:
  all: null
  arm:
    space: pendulum_arm
    methods:
      fixed_design: [algorithm.total_steps=1000]
"""


def test_all_spaces_beside_an_entry_and_overrides_for_applicable_algorithms(example_registry, tmp_path) -> None:
    """``all`` beside explicit entries adds every other registered space; a space's overrides for some of
    its applicable algorithms reach only those; methods with ``algorithm.*`` overrides are multiruns of
    their own (Hydra composes a multirun without its swept groups)."""
    from coopt_core.bench.runs import multirun_args, plan_runs, sweeps
    from coopt_core.bench.suite import load_suite
    from coopt_core.errors import ConfigError, CooptError
    from coopt_core.registry import get_registry

    path = tmp_path / "suite.yaml"
    path.write_text(APPLICABLE_WITH_OVERRIDES)
    suite = load_suite(str(path), example_registry)
    assert "pendulum_arm" not in suite.spaces and set(suite.spaces) >= {"arm"}  # 'arm' is the pendulum arm
    arm = suite.spaces["arm"]
    assert arm.methods["fixed_design"] == ("algorithm.total_steps=1000",) and arm.methods["coopt"] == ()
    batches = sweeps([r for r in plan_runs(suite, tmp_path / "out") if r.space == "arm"])
    together = [b for b in batches if len({r.algorithm for r in b}) > 1]
    assert len(together) == 1 and {r.algorithm for r in together[0]} >= {"coopt", "random_search"}
    assert "fixed_design" not in {r.algorithm for r in together[0]}
    alone = next(b for b in batches if b[0].algorithm == "fixed_design")
    assert "+algorithm=fixed_design" in multirun_args(alone, tmp_path / "out")

    path.write_text(APPLICABLE_WITH_OVERRIDES.replace("fixed_design:", "fixed_desing:"))
    with pytest.raises(CooptError, match="spaces.arm.methods.fixed_desing: Unknown algorithm 'fixed_desing'"):
        load_suite(str(path), example_registry)
    path.write_text(APPLICABLE_WITH_OVERRIDES.replace("fixed_design:", "knn:"))  # the beacons' algorithm
    with pytest.raises(ConfigError, match="spaces.arm.methods.knn: algorithm 'knn' does not accept space "
                                          "'pendulum_arm'; the ones that do: .*fixed_design"):
        load_suite(str(path), get_registry(), lambda key: key == "arm")
