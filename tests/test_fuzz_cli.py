"""Property: whatever the overrides, values or damaged files, ``coopt`` exits 0, 2 or 130 without a traceback.

Hypothesis throws random overrides and values at ``coopt run`` (the example plugin's pendulum) and
truncated, bit-flipped or replaced run files at ``coopt resume``, ``eval``, ``report`` and ``compare``.
The commands run in this process (a subprocess each would cost seconds), so an exception escaping
:func:`coopt_core.cli.main` counts as a traceback too. ``COOPT_FUZZ_EXAMPLES`` raises the number of
examples for a longer search.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import traceback
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from coopt_core import cli as coopt_cli
from coopt_core import registry as registry_module
from coopt_core.registry import Registry
from tests.conftest import EXAMPLE

EXAMPLES = int(os.environ.get("COOPT_FUZZ_EXAMPLES", "10"))
# No shrinking (each example is a whole command, and the examples are short already) and no
# "explain" phase: its tracing makes Hydra believe a debugger runs and re-raise what it reports.
BOUNDED = settings(deadline=None, suppress_health_check=list(HealthCheck), database=None,
                   phases=[Phase.explicit, Phase.generate])
FIXED = ["budget=smoke", "progress=false"]
KEYS = ["seed", "checkpoint_every", "keep_checkpoints", "top_k", "threads", "progress", "trainer.population",
        "trainer.elite_fraction", "sim.dt", "sim.max_torque", "sim.executor", "space.max_length", "task.horizon",
        "algorithm.total_steps", "algorithm.designs_per_iter", "distribution.lr", "+sim", "+trainer", "+algorithm",
        "+space", "budget", "+nonsense", "trainer.nope", "~task"]
VALUES = ["0", "1", "-1", "2.5", "abc", "null", "true", "[]", "[0.5]", "[1,2]", "{a: 1}", "${oops}", "'", "1e9",
          "nan", "", "pendulum", "pendulum_arm", "cem", "fixed_design", "smoke", "inline", "${seed}"]
RUN_DIRS = ["out", "afile/out", "a${seed}", "${oops}", "deep/er/out", ""]
FILES = ["checkpoints/state.pt", "checkpoints/at_0.5.pt", "checkpoints/state.json", "config.yaml", "summary.json",
         "metrics.jsonl", "designs/best.json"]


@pytest.fixture(scope="module")
def registry() -> Iterator[Registry]:
    mp = pytest.MonkeyPatch()
    mp.syspath_prepend(str(EXAMPLE))
    import coopt_pendulum_example.plugin as plugin

    reg = Registry(plugins=[plugin], load_entry_points=False)
    mp.setattr(registry_module, "_REGISTRY", reg)
    yield reg
    mp.undo()


@pytest.fixture(scope="module")
def template(registry: Registry, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run of two iterations with a kept checkpoint at half its budget."""
    root = tmp_path_factory.mktemp("template")
    code, err = coopt_in(root, "run", "+space=pendulum_arm", *FIXED, "algorithm.total_steps=14400",
                         "keep_checkpoints=[0.5]", "hydra.run.dir=run")
    assert code == 0, err
    return root / "run"


def coopt_in(cwd: Path, *args: str) -> tuple[int, str]:
    """``coopt ARGS`` in this process from ``cwd``: the exit code and what went to stderr (with a
    traceback of anything that escaped)."""
    import contextlib
    import io

    err = io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = coopt_cli.main(list(args))
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
                print(f"SystemExit escaped main: {exc.code!r}", file=err)
            except BaseException:  # noqa: BLE001 - the property: nothing escapes
                code = -1
                traceback.print_exc(file=err)
    finally:
        os.chdir(old)
    return code, err.getvalue()


def assert_clean(code: int, err: str, what: object) -> None:
    assert code in (0, 2, 130), (what, code, err[-3000:])
    assert "Traceback" not in err, (what, err[-3000:])


overrides = st.lists(st.tuples(st.sampled_from(KEYS), st.one_of(
    st.sampled_from(VALUES), st.text(st.characters(codec="ascii", exclude_categories=["Cc"]), max_size=6))),
    max_size=3)


@settings(BOUNDED, max_examples=EXAMPLES)
@given(pairs=overrides, run_dir=st.sampled_from(RUN_DIRS), named_space=st.booleans())
def test_run_with_random_overrides(registry: Registry, pairs: list[tuple[str, str]], run_dir: str,
                                   named_space: bool) -> None:
    args = ["+space=pendulum_arm"] if named_space else []
    args += [*FIXED, *(f"{k}={v}" for k, v in pairs), f"hydra.run.dir={run_dir}"]
    with tempfile.TemporaryDirectory() as tmp:
        Path(tmp, "afile").write_text("")
        code, err = coopt_in(Path(tmp), "run", *args)
    assert_clean(code, err, args)


damage = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 0.999)),
    st.tuples(st.just("flip"), st.lists(st.floats(0.0, 0.999), min_size=1, max_size=4)),
    st.tuples(st.just("replace"), st.binary(max_size=64)),
)


def apply_damage(path: Path, how: tuple) -> None:
    data = bytearray(path.read_bytes())
    kind, arg = how
    if kind == "truncate":
        path.write_bytes(bytes(data[: int(len(data) * arg)]))
    elif kind == "flip":
        for where in arg:
            if data:
                data[int(len(data) * where)] ^= 0x5A
        path.write_bytes(bytes(data))
    else:
        path.write_bytes(arg)


@settings(BOUNDED, max_examples=2 * EXAMPLES)
@given(command=st.sampled_from(["resume", "eval", "report", "compare"]), name=st.sampled_from(FILES), how=damage)
def test_damaged_run_files(template: Path, command: str, name: str, how: tuple) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        shutil.copytree(template, run)
        apply_damage(run / name, how)
        code, err = coopt_in(Path(tmp), command, str(run))
    assert_clean(code, err, (command, name, how))
