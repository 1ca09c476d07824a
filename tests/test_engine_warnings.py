"""A design whose simulation explodes: one counted line per kind of engine warning and iteration on the
terminal, the warnings' texts in coopt.log, and the share of unstable episodes in summary.json and the
final lines."""

from __future__ import annotations

import json
import os
import re
import sys
import threading

import pytest

from coopt_core import cli as coopt_cli
from coopt_core.loggers import EngineWarnings, report_engine_warning
from coopt_core.loggers.engine import MAX_TEXTS, engine_warning_lines

QACC = "Nan, Inf or huge value in QACC"
COUNTED = re.compile(r"^\[coopt\] (iteration \d+|the final evaluation): [\d,]+ MuJoCo warnings? "
                     rf"'{re.escape(QACC)}' \(see coopt\.log\)$")


def test_an_exploding_design_prints_counted_lines(monkeypatch, tmp_path, capfd):
    pytest.importorskip("coopt_mujoco")
    pytest.importorskip("coopt_roboschool")
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / "run"
    # a control period of 0.5 s: the Hopper's simulation diverges in nearly every step
    code = coopt_cli.main(["run", "+space=hopper", "+sim=mujoco", "budget=smoke", "progress=false", "threads=1",
                           "task.timestep=0.5", "task.max_steps=50", "algorithm.eval_episodes=1", "loggers=[]",
                           f"hydra.run.dir={run_dir}"])
    out, err = capfd.readouterr()  # what reached the file descriptors, MuJoCo's own prints included
    assert code == 0, err
    warning_lines = [line for line in err.splitlines() if QACC in line]
    assert 1 <= len(warning_lines) <= 3, err[:2000]  # two iterations and the final evaluation
    assert all(COUNTED.match(line) for line in warning_lines), warning_lines
    counted = sum(int(re.search(r": ([\d,]+) MuJoCo", line).group(1).replace(",", "")) for line in warning_lines)
    assert counted > 100

    log = (run_dir / "coopt.log").read_text()
    assert all(line in log for line in warning_lines)
    details = re.findall(r"^\[coopt\] +([\d,]+) x (Nan, Inf or huge value in QACC at DOF \d+\..*)$", log, re.M)
    assert details and len(details) <= 3 * MAX_TEXTS
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()  # MuJoCo's own log file is not written

    unstable = json.loads((run_dir / "summary.json").read_text())["unstable_episodes"]
    assert unstable["count"] >= counted - 1 and unstable["episodes"] >= unstable["count"]
    assert unstable["fraction"] == pytest.approx(unstable["count"] / unstable["episodes"], abs=1e-6)
    assert unstable["fraction"] > 0.5
    assert re.search(rf"unstable episodes: ({unstable['count']:,} of {unstable['episodes']:,}|all)", out), out


def test_warnings_from_threads_are_counted_by_kind_and_counted_on_stderr_where_nothing_collects(capsys):
    def warn(thread: int) -> None:
        for i in range(500):
            report_engine_warning("Engine", "kind A" if i % 5 else "kind B", f"detail {thread}.{i % 20}")

    with EngineWarnings() as tally:
        threads = [threading.Thread(target=warn, args=(t,)) for t in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        tallies = tally.take()
        assert tally.take() == []  # each warning is reported once
    assert [(t.kind, t.count) for t in tallies] == [("kind A", 1600), ("kind B", 400)]
    terminal, details = engine_warning_lines(tallies, "iteration 3")
    assert terminal == ["[coopt] iteration 3: 1,600 Engine warnings 'kind A' (see coopt.log)",
                        "[coopt] iteration 3: 400 Engine warnings 'kind B' (see coopt.log)"]
    # kind A: 64 texts of 25 warnings each, kind B: 16 texts; MAX_TEXTS of each are written out
    assert sum(" x detail " in line for line in details) == 2 * MAX_TEXTS
    rest = [f"[coopt]     and {(n - MAX_TEXTS) * 25:,} warnings with {n - MAX_TEXTS} other texts" for n in (64, 16)]
    assert [details[MAX_TEXTS + 1], details[-1]] == rest

    for i in range(1000):
        report_engine_warning("Engine", "kind C", f"said where nothing collects, {i}")
    assert capsys.readouterr().err.splitlines() == ["Engine warning: said where nothing collects, 0", *[
        f"Engine warning 'kind C': {n:,} times so far in process {os.getpid()}" for n in (10, 100, 1000)]]


def test_train_results_count_their_unstable_episodes_for_every_algorithm():
    import numpy as np

    from coopt_core.batch import EpisodeRecord
    from coopt_core.trainer import TrainResult

    result = TrainResult(np.zeros(2), 10, [EpisodeRecord(0, 1.0, 5), EpisodeRecord(1, 0.0, 3, unstable=True)])
    assert result.episode_counts() == {"episodes": 2, "unstable_episodes": 1}
    assert TrainResult(np.zeros(1), 10).episode_counts() == {}  # a trainer that reports no episodes
