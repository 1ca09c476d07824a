"""docs/plugins.md done as written: its code blocks make a plugin that installs, runs and passes its contracts.

The page's fenced blocks run in order, as a reader would run them:

- a ``python``, ``toml`` or ``yaml`` block starts with ``# file: PATH`` and is written to ``PATH``,
  relative to the directory the reader's shell is in;
- a ``bash`` block runs in bash (``set -euo pipefail``) in the directory the previous block left.
  ``pip`` installs into a private virtual environment that sees this environment's packages (offline,
  without build isolation), so this environment is not touched; ``pytest`` and ``coopt`` are that
  environment's;
- a ``text`` block right after a ``bash`` block is that block's output: its lines must appear, in
  order, in what the commands printed. Other ``text`` blocks (a directory layout) are not run.

A block in any other language fails the test, so no snippet goes unchecked.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    from pip._vendor import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
PAGE = REPO / "docs" / "plugins.md"
FILE_MARKER = re.compile(r"^# file: (\S+)$")
FILE_LANGS = ("python", "toml", "yaml")
PLUGIN = "cart"
"""The entry-point name of the page's plugin."""


@dataclass
class Block:
    """One fenced code block of a markdown page."""

    lang: str
    text: str
    line: int  # of the opening fence, 1-based

    @property
    def where(self) -> str:
        return f"{PAGE.relative_to(REPO)}:{self.line} ({self.lang} block)"

    @property
    def path(self) -> str | None:
        """The file a ``# file: PATH`` block goes to."""
        first = self.text.split("\n", 1)[0]
        m = FILE_MARKER.match(first)
        return m.group(1) if m else None


def blocks(page: Path = PAGE) -> list[Block]:
    """The fenced blocks of ``page``, in order."""
    out: list[Block] = []
    lang, start, body = None, 0, []
    for i, line in enumerate(page.read_text().splitlines(), 1):
        if lang is None:
            m = re.match(r"^```(\S*)\s*$", line)
            if m:
                lang, start, body = m.group(1), i, []
        elif line.startswith("```"):
            out.append(Block(lang, "\n".join(body) + "\n", start))
            lang = None
        else:
            body.append(line)
    assert lang is None, f"{page}:{start}: unclosed code block"
    return out


def test_every_block_is_a_file_or_a_command() -> None:
    page = blocks()
    assert any(b.lang == "bash" for b in page) and any(b.path for b in page)
    for b in page:
        assert b.lang in (*FILE_LANGS, "bash", "text"), f"{b.where}: no test runs '{b.lang}' blocks"
        if b.lang in FILE_LANGS:
            assert b.path, f"{b.where}: a {b.lang} block starts with '# file: PATH'"
            if b.lang == "python":
                ast.parse(b.text, filename=b.path)
            elif b.lang == "toml":
                tomllib.loads(b.text)
            else:
                yaml.safe_load(b.text)


def test_pyproject_declares_what_an_install_needs() -> None:
    (toml,) = [tomllib.loads(b.text) for b in blocks() if b.path == "pyproject.toml"]
    project = toml["project"]
    assert project.get("name") and project.get("version"), "pip refuses a project without name and version"
    assert "coopt-core" in project["dependencies"]
    assert PLUGIN in project["entry-points"]["coopt"], "the entry point makes the package a plugin"
    assert any(r.startswith("pytest") for r in project["optional-dependencies"]["test"])
    assert toml["build-system"]["build-backend"]
    package = project["entry-points"]["coopt"][PLUGIN].split(".")[0]
    assert any(g.endswith(".yaml") for g in toml["tool"]["setuptools"]["package-data"][package])


def _anchor(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", heading.strip().lower()))


@pytest.mark.parametrize("page", ["docs/plugins.md", "docs/architecture.md"])
def test_links_resolve(page: str) -> None:
    path = REPO / page
    text = path.read_text()
    anchors = {_anchor(h) for h in re.findall(r"^#+ (.+)$", text, flags=re.M)}
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"^[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        if file:
            assert (path.parent / file).exists(), f"{page}: broken link {target}"
        elif anchor:
            assert anchor in anchors, f"{page}: no heading for #{anchor}"


def _private_env(root: Path) -> dict[str, str]:
    """A virtual environment that sees this one's packages, and shims for the page's commands."""
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    parent = sysconfig.get_paths()["purelib"]
    Path(site, "_parent_env.pth").write_text(f"import site; site.addsitedir({parent!r})\n")
    shims = root / "bin"
    shims.mkdir()
    scripts = {
        # the dependencies are already installed here: no index, and this environment's setuptools
        "pip": 'if [ "${1:-}" = install ]; then shift; set -- install --no-build-isolation "$@"; fi\n'
               f'exec "{sys.executable}" -m pip --python "{py}" "$@"',
        "pytest": f'exec "{py}" -m pytest -p no:cacheprovider "$@"',
        "coopt": f'exec "{py}" -m coopt_core "$@"',
    }
    for name, body in scripts.items():
        (shims / name).write_text(f"#!/usr/bin/env bash\n{body}\n")
        (shims / name).chmod(0o755)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "COOPT_DISABLE_PLUGINS") and not k.startswith("PYTEST_")}
    env.update(PATH=f"{shims}{os.pathsep}{env.get('PATH', '')}", PIP_NO_INDEX="1", PIP_NO_CACHE_DIR="1",
               PIP_DISABLE_PIP_VERSION_CHECK="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg", HYDRA_FULL_ERROR="1")
    return env


def _in_order(expected: list[str], printed: list[str]) -> bool:
    it = iter(printed)
    return all(any(line == p.rstrip() for p in it) for line in expected)


def test_the_page_makes_a_plugin_that_passes_its_contracts(tmp_path: Path) -> None:
    env = _private_env(tmp_path)
    cwd = tmp_path / "home"
    cwd.mkdir()
    where = tmp_path / "cwd"
    outputs: dict[str, str] = {}
    previous: Block | None = None
    for b in blocks():
        if b.path:
            target = cwd / b.path
            assert target.parent.is_dir(), f"{b.where}: {target.parent} does not exist when the page writes {b.path}"
            target.write_text(b.text)
        elif b.lang == "bash":
            res = subprocess.run(["bash", "-c", f"set -euo pipefail\n{b.text}\npwd > '{where}'"], cwd=cwd, env=env,
                                 capture_output=True, text=True, timeout=300)
            assert res.returncode == 0, f"{b.where} failed:\n{b.text}\n{res.stdout}\n{res.stderr}"
            cwd = Path(where.read_text().strip())
            outputs[b.text] = res.stdout + res.stderr
        elif b.lang == "text" and previous is not None and previous.lang == "bash":
            expected = [line.rstrip() for line in b.text.splitlines() if line.strip()]
            printed = outputs[previous.text].splitlines()
            assert _in_order(expected, printed), (
                f"{b.where}: the output shown is not what\n{previous.text}printed:\n{outputs[previous.text]}")
        previous = b

    def output_of(command: str) -> str:
        found = [out for text, out in outputs.items() if re.search(rf"^{re.escape(command)}\b", text, flags=re.M)]
        assert found, f"the page runs no '{command}'"
        return found[0]

    tests = output_of("pytest")
    summaries = re.findall(r"^=*\s*(\d+ \w+.*) in [\d.]+s", tests, flags=re.M)
    assert len(summaries) == 1 and re.fullmatch(r"\d+ passed(, \d+ warnings?)?", summaries[0]), tests  # none skipped
    listing = output_of("coopt list")
    assert "failed to load" not in listing, listing
    mine = re.findall(rf"^  (\S+)\s+{PLUGIN}\s", listing, flags=re.M)
    assert len(mine) >= 3, f"plugin '{PLUGIN}' should list its space, simulator and task:\n{listing}"
    assert "run finished" in output_of("coopt run"), output_of("coopt run")
    (summary,) = cwd.glob("runs/*/*/summary.json")
    assert json.loads(summary.read_text())["space"] == PLUGIN
