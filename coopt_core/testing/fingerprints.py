"""Checks of a component's device path through a fingerprint: the numbers a short computation produces
(losses, log-probabilities, parameter sums), compared with recorded CPU numbers and across devices::

    from coopt_core.testing.fingerprints import assert_fingerprint, needs_cuda

    def test_cpu_numbers_are_unchanged():
        assert_fingerprint(fingerprint(), PINNED)          # the same float operations as recorded

    @needs_cuda
    def test_cuda_gives_the_cpu_numbers():
        assert_fingerprint(fingerprint("cuda"), fingerprint("cpu"), rtol=1e-3, atol=1e-4)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pytest
import torch

needs_cuda = pytest.mark.skipif(
    not torch.cuda.is_available(),
    reason=f"no CUDA device is visible to torch (torch.version.cuda={torch.version.cuda}): the CUDA path is "
           "checked where one is",
)
"""Skip a test where torch sees no CUDA device."""


def assert_fingerprint(got: Mapping[str, Sequence[float]], expected: Mapping[str, Sequence[float]],
                       rtol: float = 1e-9, atol: float = 0.0) -> None:
    """Every entry of ``got`` is close to ``expected``'s (by default: to 1e-9 relative, i.e. the same
    float operations in the same order), and both name the same entries.

    Raises:
        AssertionError: Naming the first entry that differs.
    """
    assert got.keys() == expected.keys(), f"entries {sorted(got)} != {sorted(expected)}"
    for key in expected:
        np.testing.assert_allclose(got[key], expected[key], rtol=rtol, atol=atol, err_msg=key)


__all__ = ["assert_fingerprint", "needs_cuda"]
