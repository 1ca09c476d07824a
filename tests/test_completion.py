"""Shell completion: Hydra's bash script for ``coopt``, run by a real bash against the installed plugins."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from coopt_core import cli
from coopt_core.completion import TypedLine, complete_words, parse_request, typed_line
from coopt_core.errors import ConfigError, UnknownComponentError
from coopt_core.registry import get_registry

LINES = {  # a line up to the cursor -> candidates that must be offered
    "coopt r": {"run", "report", "resume"},
    "coopt run +space=": {"+space=hopper", "+space=beacon_grid", "+space=soft_crawler"},
    "coopt run +space=hopper trainer.target": {"trainer.target_kl="},
}


@pytest.fixture(scope="module")
def bash_script() -> str:
    """``coopt run -sc install=bash``'s output."""
    proc = subprocess.run([str(Path(sys.executable).parent / "coopt"), "run", "-sc", "install=bash"],
                          capture_output=True, text=True, timeout=120, check=True)
    return proc.stdout


def _bash_complete(script: str, lines: list[str]) -> list[list[str]]:
    """COMPREPLY for each line, from the completion function the script defines, called as bash calls it."""
    calls = []
    for line in lines:
        words = line.split()
        cword = len(words) if line.endswith(" ") else len(words) - 1
        calls.append(f"COMP_LINE={shlex.quote(line)}; COMP_POINT=${{#COMP_LINE}}; "
                     f"COMP_WORDS=({' '.join(shlex.quote(w) for w in words)}); COMP_CWORD={cword}; "
                     "COMPREPLY=(); hydra_bash_completion; echo \"${COMPREPLY[*]}\"")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    proc = subprocess.run(["bash", "-c", script + "\n" + "\n".join(calls)], capture_output=True, text=True,
                          env=env, timeout=300, check=True)
    replies = proc.stdout.splitlines()[-len(lines):]
    assert len(replies) == len(lines), proc.stdout + proc.stderr
    return [reply.split() for reply in replies]


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_completes_commands_groups_options_and_keys(bash_script: str) -> None:
    assert "complete -o nospace -o default -F hydra_bash_completion coopt" in bash_script
    replies = _bash_complete(bash_script, list(LINES))
    for (line, wanted), reply in zip(LINES.items(), replies):
        assert wanted <= set(reply), (line, reply)
    commands, spaces, keys = replies
    assert set(commands) == {"run", "report", "resume"}
    assert all(s.startswith("+space=") for s in spaces)
    assert keys == ["trainer.target_kl="]  # the default trainer ppo's key, from the components coopt adds


def test_info_completes_types_and_names() -> None:
    registry = get_registry()
    assert complete_words(TypedLine("info", [], "s"), cli.COMMANDS, lambda: registry) == ["sim", "space"]
    names = complete_words(TypedLine("info", ["space"], ""), cli.COMMANDS, lambda: registry)
    assert {"hopper", "beacon_grid"} <= set(names) and "mujoco" not in names
    assert complete_words(TypedLine("resume", [], "ru"), cli.COMMANDS, lambda: registry) == []  # file names


def test_typed_line_splits_at_the_cursor() -> None:
    def split(line: str, point: int | None = None) -> TypedLine:
        env = {"COMP_LINE": line} | ({} if point is None else {"COMP_POINT": str(point)})
        return typed_line(env)

    assert split("coopt ") == TypedLine(None, [], "")
    assert split("/x/bin/coopt ru") == TypedLine(None, [], "ru")
    assert split("coopt run -m +space=hopper seed=") == TypedLine("run", ["-m", "+space=hopper"], "seed=")
    assert split("coopt run +space=hopper ") == TypedLine("run", ["+space=hopper"], "")
    assert split("coopt run +space=ho seed=1", point=len("coopt run +space=ho")) == TypedLine("run", [], "+space=ho")


def test_bad_requests_are_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert parse_request(["query=zsh"]).shell == "zsh"
    with pytest.raises(UnknownComponentError, match="Did you mean 'bash'"):
        parse_request(["install=bsh"])
    with pytest.raises(ConfigError, match="ACTION=SHELL"):
        parse_request([])
    assert cli.main(["-sc", "complete=bash"]) == 2
    assert "Unknown shell completion action 'complete'" in capsys.readouterr().err
