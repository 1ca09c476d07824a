"""Shared fixtures."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture
def tiny():
    from coopt_grammar import grammar_from_yaml
    from coopt_grammar.testing import TINY

    return grammar_from_yaml(TINY, "tiny.yaml")
