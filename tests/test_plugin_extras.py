"""Each plugin declares what its registered components import, and the extras the docs name exist.

A fresh ``pip install`` of each plugin would download or build torch, PyBullet and the rest, minutes
each. Instead each plugin gets a new virtual environment whose ``site-packages`` links the installed
files of exactly the plugin's requirements (from its ``pyproject.toml``, then each requirement's own,
closed over), at versions that satisfy the specifiers; ``plugin_probe.py`` then loads the plugin,
imports its modules and builds its components there. A requirement missing from a ``pyproject.toml``
is missing from that environment, so the probe fails with the module's name.
"""

from __future__ import annotations

import ast
import functools
import re
import subprocess
import sys
import sysconfig
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    from pip._vendor import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PYPROJECTS = {canonicalize_name(tomllib.loads(p.read_text())["project"]["name"]): p
              for p in [ROOT / "pyproject.toml", *sorted(ROOT.glob("plugins/*/pyproject.toml"))]}
PLUGINS = sorted(p.parent.name for p in ROOT.glob("plugins/*/pyproject.toml"))
TOY_SEARCHES = {"rl": ["cmaes", "bayesopt"]}  # design searches whose libraries import more when they run
SITE = Path(sysconfig.get_paths()["purelib"])


def installed(name: str) -> metadata.Distribution:
    """The distribution installed in ``site-packages`` (never an ``.egg-info`` of a source tree on
    ``sys.path``, as under ``python -m pytest`` from the repository root).

    Raises:
        metadata.PackageNotFoundError: For a distribution that is not installed there.
    """
    for dist in metadata.distributions(name=name, path=[str(SITE)]):
        return dist
    raise metadata.PackageNotFoundError(name)


def project(name: str) -> dict:
    """The ``[project]`` table of one of this repository's packages."""
    return tomllib.loads(PYPROJECTS[canonicalize_name(name)].read_text())["project"]


def requirements(name: str, extras: Iterable[str] = ()) -> list[Requirement]:
    """What a distribution requires with ``extras``: from its ``pyproject.toml`` where it is one of
    ours (the source, not metadata that a reinstall would refresh), else from its installed metadata."""
    if canonicalize_name(name) in PYPROJECTS:
        table = project(name)
        texts = list(table.get("dependencies", []))
        for extra in extras:
            texts += table.get("optional-dependencies", {})[extra]
        return [Requirement(t) for t in texts]
    wanted = [{"extra": e} for e in (*extras, "")]
    return [r for r in map(Requirement, installed(name).requires or [])
            if r.marker is None or any(r.marker.evaluate(env) for env in wanted)]


def closure(name: str, extras: Iterable[str] = ()) -> dict[str, metadata.Distribution]:
    """The installed distributions that ``pip install NAME[EXTRAS]`` would bring, by canonical name.

    Raises:
        AssertionError: A requirement that is not installed, or installed at a version outside its specifier.
    """
    found: dict[str, metadata.Distribution] = {}
    todo = [(name, tuple(extras), "the request")]
    while todo:
        dist_name, dist_extras, wanted_by = todo.pop()
        key = canonicalize_name(dist_name)
        if key not in found:
            try:
                found[key] = installed(dist_name)
            except metadata.PackageNotFoundError:
                raise AssertionError(f"{dist_name}, required by {wanted_by}, is not installed") from None
        for req in requirements(dist_name, dist_extras):
            if req.marker is not None and not req.marker.evaluate({"extra": ""}):
                continue
            todo.append((req.name, tuple(req.extras), dist_name))
            try:
                version = installed(req.name).version
            except metadata.PackageNotFoundError:
                continue  # reported when popped
            assert req.specifier.contains(version, prereleases=True), (
                f"{dist_name} requires {req}, but {req.name} {version} is installed")
    return found


def in_site(dist: metadata.Distribution) -> list[Path]:
    """The paths, relative to ``site-packages``, that a distribution installed there."""
    return [Path(f) for f in dist.files or [] if Path(f).parts[0] != ".."]


@functools.cache
def site_owners() -> dict[str, frozenset[str]]:
    """For each entry of ``site-packages``, the distributions that installed into it."""
    owners: dict[str, set[str]] = {}
    for dist in metadata.distributions():
        if Path(str(dist.locate_file(""))).resolve() == SITE.resolve():  # not an .egg-info in a source tree
            name = canonicalize_name(dist.metadata["Name"])
            for path in in_site(dist):
                owners.setdefault(path.parts[0], set()).add(name)
    return {name: frozenset(dists) for name, dists in owners.items()}


def link_site(target: Path, dists: Iterable[metadata.Distribution]) -> None:
    """Link the installed files of ``dists`` into ``target``: a whole entry of ``site-packages`` where
    only they installed into it, else file by file (a namespace package shared with other distributions)."""
    dists = list(dists)
    ours = {canonicalize_name(d.metadata["Name"]) for d in dists}
    owners = site_owners()
    for dist in dists:
        for path in in_site(dist):
            whole = owners.get(path.parts[0], frozenset()) <= ours
            link = target / (path.parts[0] if whole else path)
            if not link.exists() and not link.is_symlink():
                link.parent.mkdir(parents=True, exist_ok=True)
                link.symlink_to(SITE / link.relative_to(target))


def plugin_project(plugin: str) -> dict:
    """The ``[project]`` table of ``plugins/<plugin>/pyproject.toml``."""
    return tomllib.loads((ROOT / "plugins" / plugin / "pyproject.toml").read_text())["project"]


def plugin_environment(plugin: str, where: Path) -> Path:
    """A virtual environment with ``plugins/<plugin>`` and its requirements only; returns its python."""
    name = plugin_project(plugin)["name"]
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(where)], check=True)
    python = where / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    link_site(site, closure(name).values())
    return python


def plugin_packages(plugin: str) -> list[str]:
    """The importable packages of ``plugins/<plugin>``."""
    return sorted(p.parent.name for p in (ROOT / "plugins" / plugin).glob("*/__init__.py")
                  if p.parent.name.startswith("coopt_"))


@pytest.mark.parametrize("plugin", PLUGINS)
def test_plugin_works_with_its_declared_requirements_alone(plugin: str, tmp_path: Path) -> None:
    python = plugin_environment(plugin, tmp_path / "venv")
    searches = TOY_SEARCHES.get(plugin, [])
    entry_points = plugin_project(plugin).get("entry-points", {}).get("coopt", {})
    name = plugin if plugin in entry_points else "-"
    assert name == "-" or len(entry_points) == 1, entry_points
    command = [str(python), str(ROOT / "tests" / "plugin_probe.py"), name, *plugin_packages(plugin),
               *(["--toy-search", *searches] if searches else [])]
    proc = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, f"plugins/{plugin} with its requirements alone:\n{proc.stdout}{proc.stderr[-3000:]}"


def imported_modules(plugin: str) -> dict[str, str]:
    """The top-level modules that the packages of ``plugins/<plugin>`` import (anywhere in a module,
    lazily too), each with one file that imports it; the standard library and the packages themselves
    left out."""
    own = set(plugin_packages(plugin))
    found: dict[str, str] = {}
    for package in own:
        for path in sorted((ROOT / "plugins" / plugin / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                         [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else [])
                for name in names:
                    top = name.split(".")[0]
                    if top not in sys.stdlib_module_names and top not in own:
                        found.setdefault(top, str(path.relative_to(ROOT)))
    return found


@pytest.mark.parametrize("plugin", PLUGINS)
def test_plugin_declares_what_it_imports(plugin: str) -> None:
    declared = {canonicalize_name(Requirement(r).name) for r in plugin_project(plugin).get("dependencies", [])}
    providers = metadata.packages_distributions()
    for module, where in imported_modules(plugin).items():
        dists = ({canonicalize_name(module.replace("_", "-"))} if module.startswith("coopt_")
                 else {canonicalize_name(d) for d in providers.get(module, [])})
        assert dists & declared, (f"{where} imports {module} (from {sorted(dists) or 'no installed distribution'}), "
                                  f"which plugins/{plugin}/pyproject.toml does not declare: {sorted(declared)}")


INSTALL = re.compile(r"pip install\s+(?:-[-\w]+\s+)*(.+)")
TARGET = re.compile(r"""['"]?(\.|[\w./-]*plugins/[\w-]+|coopt-[\w-]+)\[([\w,-]+)\]['"]?""")


def test_extras_named_in_the_docs_exist() -> None:
    named = []
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "bench").glob("**/*.md"))]:
        for line in doc.read_text().splitlines():
            for match in INSTALL.finditer(line):
                for target, extras in TARGET.findall(match.group(1)):
                    pyproject = (ROOT / "pyproject.toml" if target == "." else
                                 PYPROJECTS.get(canonicalize_name(target)) or ROOT / target / "pyproject.toml")
                    declared = tomllib.loads(pyproject.read_text())["project"].get("optional-dependencies", {})
                    for extra in extras.split(","):
                        named.append(extra)
                        assert extra in declared, (f"{doc.relative_to(ROOT)} installs {target}[{extra}]; "
                                                   f"{pyproject.relative_to(ROOT)} declares {sorted(declared)}")
    assert "bench" in named  # the parser found the install lines
