"""The run's device: resolving ``device=auto|cpu|cuda|cuda:N``, its errors, and how components inherit it."""

from __future__ import annotations

import types

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from coopt_core import hookimpl
from coopt_core.device import generator_device, resolve_device, to_device, to_numpy
from coopt_core.errors import ConfigError
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.runner import check_run_setting, check_run_settings


class Holder:
    """A component that owns tensors: it declares a ``device``."""

    def __init__(self, size: int = 2, device: str | None = None) -> None:
        self.size, self.device = size, device


class Plain:
    """A component without tensors: no ``device``."""

    def __init__(self, size: int = 2) -> None:
        self.size = size


def _registry() -> Registry:
    def register_trainers(register):
        register(Holder, name="holder")
        register(Plain, name="plain")

    plugin = types.ModuleType("devices")
    plugin.register_trainers = hookimpl(register_trainers)  # type: ignore[attr-defined]
    return Registry(plugins=[plugin], load_entry_points=False)


def _ctx(cfg: dict, device: str) -> RunContext:
    return RunContext(cfg=OmegaConf.create(cfg), space=None, simulator=None, task=None, seed=0,  # type: ignore[arg-type]
                      np_rng=np.random.default_rng(0), torch_gen=torch.Generator(), run_dir=None,  # type: ignore[arg-type]
                      registry=_registry(), device=torch.device(device))


@pytest.fixture
def no_cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


@pytest.fixture
def two_gpus(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)


def test_cpu_and_auto_without_cuda(no_cuda):
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(" CPU ") == torch.device("cpu")
    assert resolve_device("auto") == torch.device("cpu")
    assert resolve_device(None) == torch.device("cpu")  # a component built outside a run
    assert resolve_device(torch.device("cpu")) == torch.device("cpu")


def test_auto_and_cuda_indices_where_cuda_is_visible(two_gpus):
    assert resolve_device("auto") == torch.device("cuda")
    assert resolve_device("cuda:1") == torch.device("cuda", 1)
    with pytest.raises(ConfigError, match=r"names CUDA device 2, but torch sees 2 \(cuda:0 to cuda:1\)"):
        resolve_device("cuda:2")


def test_cuda_without_cuda_says_why_and_the_options(no_cuda, monkeypatch):
    monkeypatch.setattr(torch.version, "cuda", None)
    with pytest.raises(ConfigError) as err:
        resolve_device("cuda")
    text = str(err.value)
    assert "'cuda'" in text and "no CUDA device is visible" in text and "CPU build" in text
    assert "device=cpu" in text and "auto, cpu, cuda, cuda:N" in text
    monkeypatch.setattr(torch.version, "cuda", "12.4")
    with pytest.raises(ConfigError, match="built for CUDA 12.4.*no GPU or driver is visible"):
        resolve_device("cuda:0")


@pytest.mark.parametrize("value,hint", [("cdua", "cuda"), ("gpu", "cuda"), ("cpus", "cpu"), ("atuo", "auto")])
def test_unknown_names_suggest_the_closest(value, hint):
    with pytest.raises(ConfigError, match=f"Did you mean '{hint}'.*Valid options: auto, cpu, cuda, cuda:N"):
        resolve_device(value)


def test_the_run_setting_is_checked_before_a_run_starts(no_cuda):
    check_run_setting("device", "auto")
    check_run_setting("device", "cpu")
    with pytest.raises(ConfigError, match="Did you mean 'cuda'"):
        check_run_setting("device", "cudaa")
    with pytest.raises(ConfigError, match="no CUDA device is visible"):
        check_run_settings(OmegaConf.create({"seed": 0, "device": "cuda"}))
    with pytest.raises(ConfigError, match="device=3 .*must be one of auto, cpu, cuda, cuda:N"):
        check_run_setting("device", 3)


def test_components_that_declare_a_device_inherit_the_runs():
    ctx = _ctx({"trainer": {"name": "holder", "size": 3}}, "cpu")
    assert ctx.make("trainer").device == "cpu"
    ctx = _ctx({"trainer": {"name": "holder", "device": None}}, "meta")  # any device the run resolved
    assert ctx.make("trainer").device == "meta"
    ctx = _ctx({"trainer": {"name": "plain", "size": 3}}, "meta")
    assert ctx.make("trainer").size == 3  # no device parameter: nothing is passed


def test_a_components_own_device_overrides_the_runs():
    ctx = _ctx({"trainer": {"name": "holder", "device": "cpu"}}, "meta")
    assert ctx.make("trainer").device == "cpu"


def test_the_default_context_is_on_the_cpu():
    ctx = RunContext(cfg=OmegaConf.create({}), space=None, simulator=None, task=None, seed=0,  # type: ignore[arg-type]
                     np_rng=np.random.default_rng(0), torch_gen=torch.Generator(), run_dir=None,  # type: ignore[arg-type]
                     registry=_registry())
    assert ctx.device == torch.device("cpu")


def test_draws_follow_the_generator_and_boundaries_convert():
    gen = torch.Generator().manual_seed(0)
    assert generator_device(gen) == generator_device(None) == torch.device("cpu")
    x = torch.randn(4, generator=gen, device=generator_device(gen))
    assert to_device(x, torch.device("cpu")) is x  # already there: no copy
    arr = np.arange(3.0)
    t = to_device(arr, torch.device("cpu"), torch.float32)
    assert t.dtype == torch.float32 and np.array_equal(to_numpy(t), arr)
    assert to_numpy(arr) is arr


@pytest.mark.skipif(torch.cuda.is_available(), reason="CUDA is visible here: device=cuda is valid")
def test_coopt_run_with_cuda_where_none_is_visible_exits_2_before_writing_anything(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    coopt = str(Path(sys.executable).with_name("coopt"))
    run_dir = tmp_path / "run"
    proc = subprocess.run([coopt, "run", "budget=smoke", "device=cuda", f"hydra.run.dir={run_dir}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "no CUDA device is visible" in proc.stderr and "Traceback" not in proc.stderr
    assert not run_dir.exists()


def test_a_component_device_is_a_config_key_of_every_tensor_owning_component():
    from coopt_core.config import compose_run_config

    cfg = compose_run_config(["+space=hopper", "trainer.device=cpu", "distribution.device=cpu"])
    assert cfg.device == "auto" and cfg.trainer.device == "cpu" and cfg.distribution.device == "cpu"
    cfg = compose_run_config(["+space=beacon_grid", "algorithm.device=cpu"])
    assert cfg.algorithm.device == "cpu" and cfg.distribution.device is None
