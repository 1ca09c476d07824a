"""Damaged run files and failed writes: one clear message (exit 2), the file named, nothing lost."""

from __future__ import annotations

import errno
import json
import pickle
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from coopt_core import checkpoint
from coopt_core import cli as coopt_cli
from coopt_core import registry as registry_module
from coopt_core.checkpoint import (
    CorruptCheckpointError,
    FileWriteError,
    UnsafeCheckpointError,
    load_run_state,
    load_tensors,
    save_tensors,
)
from coopt_core.compare import compare
from coopt_core.errors import ConfigError, CooptError
from coopt_core.run_files import check_output_dirs, read_config, read_json

SMOKE = ["+space=pendulum_arm", "budget=smoke", "progress=false", "algorithm.total_steps=14400"]
"""Two iterations of 7,200 steps each."""
Coopt = Callable[..., tuple[int, str]]


@pytest.fixture
def coopt(example_registry, monkeypatch, tmp_path, capsys) -> Coopt:
    """``coopt ARGS`` in this process with the example plugin; returns the exit code and stderr."""
    monkeypatch.setattr(registry_module, "_REGISTRY", example_registry)
    monkeypatch.chdir(tmp_path)

    def run(*args: str) -> tuple[int, str]:
        code = coopt_cli.main(list(args))
        return code, capsys.readouterr().err

    return run


@pytest.fixture
def finished(coopt: Coopt, tmp_path: Path) -> Path:
    """A finished run of two iterations that kept a checkpoint at half its budget (the first)."""
    code, err = coopt("run", *SMOKE, "keep_checkpoints=[0.5]", "hydra.run.dir=run")
    assert code == 0, err
    run = tmp_path / "run"
    assert load_tensors(run / "checkpoints" / "at_0.5.pt")["iteration"] == 1
    assert load_tensors(run / "checkpoints" / "state.pt")["iteration"] == 2
    return run


def truncate(path: Path, fraction: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])


def assert_one_paragraph(code: int, err: str, *fragments: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


# -- a truncated or corrupt checkpoint ---------------------------------------------------------
@pytest.mark.parametrize("command", ["resume", "eval", "report"])
def test_truncated_checkpoint_names_the_file_and_the_kept_one(coopt: Coopt, finished: Path, command: str) -> None:
    state = finished / "checkpoints" / "state.pt"
    truncate(state)
    code, err = coopt(command, str(finished))
    assert_one_paragraph(code, err, f"'{state}'", "truncated or corrupt", "at_0.5.pt", "cp ")
    assert "PytorchStreamReader" not in err


def test_following_the_advice_resumes_from_the_kept_checkpoint(coopt: Coopt, finished: Path) -> None:
    state = finished / "checkpoints" / "state.pt"
    state.write_bytes(b"")
    code, err = coopt("resume", str(finished))
    assert_one_paragraph(code, err, "is empty", "at_0.5.pt")
    shutil.copy(finished / "checkpoints" / "at_0.5.pt", state)
    code, err = coopt("resume", str(finished))
    assert code == 0, err
    assert load_tensors(state)["iteration"] == 2


def test_corrupt_checkpoint_without_a_kept_one_says_so(tmp_path: Path) -> None:
    path = tmp_path / "checkpoints" / "state.pt"
    save_tensors(path, {"iteration": 1})
    truncate(path, 0.3)
    with pytest.raises(CorruptCheckpointError, match="No earlier kept checkpoint") as info:
        load_tensors(path)
    assert str(path) in str(info.value)


def test_a_damaged_kept_checkpoint_is_not_offered(tmp_path: Path) -> None:
    ckpts = tmp_path / "checkpoints"
    save_tensors(ckpts / "state.pt", {"iteration": 4})
    save_tensors(ckpts / "at_0.25.pt", {"iteration": 1})
    save_tensors(ckpts / "at_0.5.pt", {"iteration": 2})
    truncate(ckpts / "at_0.5.pt")
    truncate(ckpts / "state.pt")
    with pytest.raises(CorruptCheckpointError) as info:
        load_tensors(ckpts / "state.pt")
    assert "at_0.25.pt" in str(info.value) and "at_0.5.pt" not in str(info.value)


def test_a_flipped_bit_in_a_tensor_is_detected(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    save_tensors(path, {"w": torch.arange(4096, dtype=torch.float32)})
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01  # inside the tensor's bytes; torch alone would load a wrong number
    path.write_bytes(bytes(data))
    with pytest.raises(CorruptCheckpointError, match="fails its checksum"):
        load_tensors(path)


def test_a_file_that_is_not_a_run_checkpoint_is_refused(tmp_path: Path) -> None:
    save_tensors(tmp_path / "state.pt", {"hparams": {}, "state": {}})
    with pytest.raises(CorruptCheckpointError, match="not a run checkpoint.*'iteration'"):
        load_run_state(tmp_path / "state.pt")


# -- a checkpoint holding code -----------------------------------------------------------------
class Planted:
    """Pickles as a call of ``exec``: loading it with plain pickle would create ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


def test_checkpoint_with_code_is_refused_in_coopts_words(coopt: Coopt, finished: Path) -> None:
    marker = finished.parent / "code_ran"
    state = finished / "checkpoints" / "state.pt"
    torch.save({"iteration": 2, "wall_time": 0.0, "algorithm": Planted(marker), "rng": {}}, state)
    for command in ("eval", "resume"):
        code, err = coopt(command, str(finished))
        assert_one_paragraph(code, err, f"'{state}'", "'exec'", "refused", "nothing in it ran", "at_0.5.pt")
        assert "weights_only" not in err and "safe_globals" not in err and "likely succeed" not in err
    assert not marker.exists()


def test_unsafe_checkpoint_error_is_still_an_unpickling_error(tmp_path: Path) -> None:
    torch.save({"x": Planted(tmp_path / "m")}, tmp_path / "evil.pt")
    with pytest.raises(UnsafeCheckpointError) as info:
        load_tensors(tmp_path / "evil.pt")
    assert isinstance(info.value, pickle.UnpicklingError) and isinstance(info.value, ConfigError)
    assert not (tmp_path / "m").exists()


# -- a full disk while checkpointing -----------------------------------------------------------
class _FullDisk:
    """A file object that writes half of what it is given, then fails as a full disk does."""

    def __init__(self, fh) -> None:
        self.fh = fh

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.fh.close()

    def write(self, data: bytes) -> int:
        self.fh.write(data[: len(data) // 2])
        self.fh.flush()
        raise OSError(errno.ENOSPC, "No space left on device")

    def __getattr__(self, name: str):
        return getattr(self.fh, name)


def test_disk_full_while_checkpointing(coopt: Coopt, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    writes: list[str] = []

    def fake_open(path, mode="r", *args, **kwargs):
        fh = open(path, mode, *args, **kwargs)
        if Path(path).name == "state.pt.tmp":
            writes.append(str(path))
            if len(writes) == 2:  # the checkpoint of the second iteration: the disk is full
                return _FullDisk(fh)
        return fh

    monkeypatch.setattr(checkpoint, "open", fake_open, raising=False)
    code, err = coopt("run", *SMOKE, "hydra.run.dir=run")
    run = tmp_path / "run"
    state = run / "checkpoints" / "state.pt"
    assert_one_paragraph(code, err, f"'{state}'", "no space left on device", "was removed", "iteration 1",
                         f"coopt resume {run}", "once there is space")
    assert not (run / "checkpoints" / "state.pt.tmp").exists()
    assert load_tensors(state)["iteration"] == 1  # the previous checkpoint is intact
    monkeypatch.delattr(checkpoint, "open")  # space again
    code, err = coopt("resume", str(run))
    assert code == 0, err
    assert json.loads((run / "summary.json").read_text())["budget_used"]["iterations"] == 2


def test_failed_write_outside_a_run_names_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(checkpoint.os, "fsync", fail)
    target = tmp_path / "controller.pt"
    with pytest.raises(FileWriteError, match="Run the command again once there is space") as info:
        save_tensors(target, {"w": torch.zeros(3)})
    assert f"'{target}'" in str(info.value)
    assert list(tmp_path.iterdir()) == []


# -- damaged text files, an output directory that cannot be made --------------------------------
def _fake_run(root: Path, name: str, score: float) -> Path:
    d = root / name
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(f"seed: 0\nspace: {{name: toy}}\nalgorithm: {{name: a{name}}}\n")
    (d / "summary.json").write_text(json.dumps({"space": "toy", "sim": "s", "algorithm": f"a{name}", "seed": 0,
                                                "best_score": score, "wall_time_s": 1.0}))
    return d


def test_compare_skips_a_corrupt_summary_with_a_warning(coopt: Coopt, tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    _fake_run(sweep, "0", 1.0)
    _fake_run(sweep, "1", 2.0)
    bad = _fake_run(sweep, "2", 3.0) / "summary.json"
    truncate(bad)
    code, err = coopt("compare", str(sweep))
    assert code == 0, err
    assert "Traceback" not in err and "warning" in err and f"'{bad}'" in err and "line 1" in err
    table = (sweep / "compare.md").read_text()
    assert "a0" in table and "a1" in table and "a2" not in table


def test_compare_skips_a_corrupt_config_and_refuses_when_nothing_is_left(tmp_path: Path, capsys) -> None:
    good = _fake_run(tmp_path, "0", 1.0)
    bad = _fake_run(tmp_path, "1", 2.0)
    (bad / "config.yaml").write_text("seed: [1\n")
    assert "a0" in compare([tmp_path])
    assert str(bad / "config.yaml") in capsys.readouterr().err
    (good / "summary.json").write_text("[1, 2]")
    with pytest.raises(CooptError, match="None of the 2 runs"):
        compare([tmp_path])


def test_resume_with_a_corrupt_config_names_the_file_and_line(coopt: Coopt, finished: Path) -> None:
    config = finished / "config.yaml"
    config.write_text(config.read_text() + "seed: [1\n")
    code, err = coopt("resume", str(finished))
    assert_one_paragraph(code, err, f"'{config}'", "is not a valid config", "line")
    assert "ParserError" not in err


def test_read_config_and_read_json_name_the_damage(tmp_path: Path) -> None:
    (tmp_path / "c.yaml").write_text("a: b: c\n")
    with pytest.raises(ConfigError, match=r"c.yaml' is not a valid config: .*line 1, column 5"):
        read_config(tmp_path / "c.yaml")
    (tmp_path / "l.yaml").write_text("- 1\n")
    with pytest.raises(ConfigError, match="ListConfig, not a mapping"):
        read_config(tmp_path / "l.yaml")
    (tmp_path / "s.json").write_text('{"a": 1, "b"')
    with pytest.raises(ConfigError, match=r"s.json' is not valid JSON .*truncated"):
        read_json(tmp_path / "s.json")
    (tmp_path / "e.json").write_text("")
    with pytest.raises(ConfigError, match="e.json' is empty"):
        read_json(tmp_path / "e.json")


def test_run_dir_that_cannot_be_created_is_one_message(coopt: Coopt, tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("")
    code, err = coopt("run", *SMOKE, "hydra.run.dir=afile/out")
    assert_one_paragraph(code, err, "hydra.run.dir=afile/out", "'afile' is a file")
    assert "NotADirectoryError" not in err


def test_check_output_dirs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")
    check_output_dirs(["hydra.run.dir=new/deep/dir", "hydra.sweep.dir=afile_${now:%H}", "seed=1"])
    with pytest.raises(CooptError, match="'afile' is a file"):
        check_output_dirs(["hydra.sweep.dir=afile/${now:%H}"])


@pytest.mark.parametrize("run_dir, fragment", [
    ("${oops}", "refers to 'oops', which the run config does not have"),
    ("out_${seed", "unclosed interpolation"),
    ("out_${nope:1}", "the resolver 'nope', which does not exist"),
])
def test_run_dir_interpolation_that_does_not_resolve_is_one_message(coopt: Coopt, tmp_path: Path, run_dir: str,
                                                                  fragment: str) -> None:
    code, err = coopt("run", *SMOKE, f"hydra.run.dir={run_dir}")
    assert_one_paragraph(code, err, f"hydra.run.dir={run_dir}", fragment)
    assert not list(tmp_path.rglob("config.yaml"))


@pytest.mark.parametrize("override, fragment", [
    ("+trainer=[cem]", "gives the trainer group a list"),
    ("budget=[1,2]", "gives the budget group a list"),
    ("+trainer=2.5", "does not name a trainer: '2.5' is a value"),
    ("~task=0", "write '~task' to remove it"),
])
def test_group_value_hydra_cannot_take_is_one_message(coopt: Coopt, override: str, fragment: str) -> None:
    code, err = coopt("run", *SMOKE, override, "hydra.run.dir=out")
    assert_one_paragraph(code, err, f"'{override}'", fragment)


def test_component_setting_that_does_not_resolve_is_a_config_error(example_registry) -> None:
    from omegaconf import OmegaConf

    node = OmegaConf.create({"trainer": {"name": "cem", "population": "${oops}"}}).trainer
    with pytest.raises(ConfigError, match="'trainer.population' of the trainer config has no usable value"):
        example_registry.create_from_config("trainer", node)
