import pickle

import numpy as np
import pytest
import torch

from coopt_core.checkpoint import load_tensors, restore_rng_state, rng_state, save_tensors
from coopt_core.errors import did_you_mean, unknown_name


def test_did_you_mean():
    assert did_you_mean("mujco", ["mujoco", "pybullet"]) == " Did you mean 'mujoco'?"
    assert did_you_mean("zzzz", ["mujoco"]) == ""


def test_unknown_name_lists_options():
    err = unknown_name("simulator", "mujco", ["pybullet", "mujoco"])
    assert str(err) == "Unknown simulator 'mujco'. Did you mean 'mujoco'? Valid options: 'mujoco', 'pybullet'."


class Evil:
    def __reduce__(self):
        return (exec, ("raise SystemExit('code ran')",))


def test_checkpoint_cannot_run_code(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"x": Evil()}, path)
    with pytest.raises(pickle.UnpicklingError):
        load_tensors(path)


def test_rng_state_round_trip(tmp_path):
    rng, gen = np.random.default_rng(3), torch.Generator().manual_seed(3)
    save_tensors(tmp_path / "s.pt", rng_state(rng, gen))
    a = (rng.random(), torch.rand(1, generator=gen).item(), torch.rand(1).item())
    rng2, gen2 = np.random.default_rng(0), torch.Generator().manual_seed(0)
    restore_rng_state(load_tensors(tmp_path / "s.pt"), rng2, gen2)
    assert (rng2.random(), torch.rand(1, generator=gen2).item(), torch.rand(1).item()) == a


def test_busy_cores_sees_a_spinning_process():
    import subprocess
    import sys
    import time

    from coopt_core.threads import available_cores, busy_cores, free_cores

    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        assert busy_cores(0.3) >= 0.8
        if available_cores() == 2:
            assert free_cores(max_age=0) == 1
    finally:
        spinner.kill()
        spinner.wait()
