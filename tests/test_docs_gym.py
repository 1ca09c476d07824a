"""The "Gymnasium" sections of docs/rigid.md, docs/grammar.md and docs/soft_fem.md run as written.

Each section's ``python`` blocks run in order in one namespace (a reader's session); any other block
in a section fails the test, so no snippet goes unchecked. The blocks are cut from the page by the
extraction of ``tests/test_docs_plugins.py``.
"""

from __future__ import annotations

import functools
import importlib.util
import re
import sys
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
SECTION = "## Gymnasium"
PAGES = ["rigid.md", "grammar.md", "soft_fem.md"]


@functools.cache
def _doc_blocks():
    name = "_coopt_test_docs_plugins"
    spec = importlib.util.spec_from_file_location(name, REPO / "tests" / "test_docs_plugins.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module.blocks


def section_blocks(page: Path) -> list:
    """The fenced blocks between the page's ``## Gymnasium`` heading and the next ``## `` heading."""
    lines = page.read_text().splitlines()
    start = lines.index(SECTION) + 1  # 1-based number of the heading
    end = next((i for i, line in enumerate(lines[start:], start + 1) if re.match(r"^## ", line)), len(lines) + 1)
    return [b for b in _doc_blocks()(page) if start < b.line < end]


@pytest.mark.parametrize("name", PAGES)
def test_gymnasium_section_runs(name, monkeypatch, tmp_path) -> None:
    page = REPO / "docs" / name
    blocks = section_blocks(page)
    assert blocks, f"{name} has no code in its {SECTION} section"
    monkeypatch.chdir(tmp_path)  # anything a snippet writes stays out of the repository
    namespace: dict = {"__name__": "__docs__"}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # SB3's small networks: more threads only contend on a shared machine
    try:
        for block in blocks:
            where = f"docs/{name}:{block.line}"
            assert block.lang == "python", f"{where}: a {block.lang!r} block in {SECTION} is not run"
            exec(compile(block.text, where, "exec"), namespace)  # noqa: S102  (the page's own code)
    finally:
        torch.set_num_threads(threads)
