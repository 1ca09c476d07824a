"""`coopt compare` groups runs that differ only in seeds, including component seeds, and names what a sweep varied."""

from __future__ import annotations

import json
from pathlib import Path

from coopt_core.compare import compare


def _run(root: Path, name: str, seed: int, algorithm: str, score: float) -> None:
    d = root / name
    d.mkdir()
    (d / "config.yaml").write_text(
        f"seed: {seed}\nspace: {{name: toy}}\nalgorithm: {{name: {algorithm}, total_steps: 100}}\n"
        f"distribution: {{name: gmm, seed: {seed}}}\n")
    (d / "summary.json").write_text(json.dumps(
        {"space": "toy", "sim": "toy_sim", "algorithm": algorithm, "seed": seed, "best_score": score,
         "score_name": "return", "wall_time_s": 1.0}))


def test_component_seeds_do_not_split_groups(tmp_path: Path) -> None:
    _run(tmp_path, "a0", 0, "coopt", 1.0)
    _run(tmp_path, "a1", 1, "coopt", 3.0)
    _run(tmp_path, "b0", 0, "fixed_design", 5.0)
    table = compare([tmp_path])
    rows = [line for line in table.splitlines() if line.startswith("| toy |")]
    assert len(rows) == 2, table
    cells = {r.split("|")[3].strip(): [c.strip() for c in r.split("|")[1:-1]] for r in rows}
    # columns: space, sim, algorithm, algorithm.name, score, mean, std, runs, seeds, wall_time_s
    assert cells["coopt"][5:9] == ["2", "1", "2", "0,1"]  # mean and std of 1 and 3 over two seeds
    assert cells["fixed_design"][5:9] == ["5", "0", "1", "0"]
    assert (tmp_path / "compare.md").exists()


def test_plot_labels_name_the_algorithm_and_only_the_settings_that_separate_its_groups() -> None:
    from coopt_core.compare import plot_labels

    varying = ["algorithm.name", "algorithm.warmup_steps", "distribution.lr"]
    rows = [
        {"algorithm": "coopt", "algorithm.name": "coopt", "algorithm.warmup_steps": "300", "distribution.lr": "0.3"},
        {"algorithm": "coopt", "algorithm.name": "coopt", "algorithm.warmup_steps": "300", "distribution.lr": "0.1"},
        {"algorithm": "fixed_design", "algorithm.name": "fixed_design", "algorithm.warmup_steps": "None",
         "distribution.lr": "0.1"},
    ]
    # warmup_steps is shared by both coopt groups and unset for fixed_design; only lr tells coopt's groups apart
    assert plot_labels(rows, varying) == ["coopt, lr=0.3", "coopt, lr=0.1", "fixed_design"]


def test_a_sweep_over_algorithms_shows_what_it_varied(cli) -> None:
    res = cli("run", "-m", "+space=pendulum_arm", "budget=smoke", "progress=false", "threads=1", "loggers=[]",
              "+algorithm=coopt,fixed_design", "hydra/launcher=basic", "hydra.sweep.dir=sweep", timeout=600)
    assert res.returncode == 0, res.stderr
    sweep = cli.cwd / "sweep"
    header = compare([sweep]).splitlines()[0]
    columns = [c.strip() for c in header.strip("|").split("|")]
    assert columns == ["space", "sim", "algorithm", "score", "mean", "std", "runs", "seeds", "wall_time_s"]
    # the algorithms' configs differ in many keys; without Hydra's record of the overrides all are shown
    for hydra_dir in sweep.glob("*/.hydra"):
        (hydra_dir / "overrides.yaml").unlink()
    columns = compare([sweep]).splitlines()[0]
    assert "algorithm.name" in columns and columns.count("algorithm.") > 2, columns


def test_shown_keys_are_the_overridden_ones_and_every_difference_without_records() -> None:
    from coopt_core.compare import shown_keys

    varying = ["algorithm.name", "algorithm.warmup_steps", "trainer.name", "trainer.lr", "distribution.lr", "top_k"]
    records = [{"space": "toy", "algorithm": "coopt", "trainer": "ppo", "distribution.lr": "0.1", "seed": "0"},
               {"space": "toy", "algorithm": "fixed_design", "trainer": "sac", "distribution.lr": "0.3", "seed": "1"}]
    # algorithm is a column anyway; a swept group shows its name, not the keys its options differ in
    assert shown_keys(varying, records) == ["trainer.name", "distribution.lr"]
    assert shown_keys(varying, [records[0], None]) == varying


def test_runs_the_overrides_do_not_tell_apart_show_every_difference(tmp_path: Path) -> None:
    for name, steps in (("a", 100), ("b", 200)):
        _run(tmp_path, name, 0, "coopt", 1.0)
        config = tmp_path / name / "config.yaml"
        config.write_text(config.read_text().replace("total_steps: 100", f"total_steps: {steps}"))
        (tmp_path / name / ".hydra").mkdir()
        (tmp_path / name / ".hydra" / "overrides.yaml").write_text("- +space=toy\n- +algorithm=coopt\n")
    header = compare([tmp_path]).splitlines()[0]
    assert "algorithm.total_steps" in header, header
