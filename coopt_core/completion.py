"""Shell completion of ``coopt`` command lines (bash, zsh, fish) through Hydra's completion plugins.

``coopt run -sc install=bash`` prints Hydra's completion script for the program ``coopt``. On TAB
the shell runs ``coopt -sc query=bash`` with the line typed so far in ``COMP_LINE`` (and the
cursor's offset in ``COMP_POINT``) and offers what it prints. This module completes the command
names and ``coopt info``'s component types and names itself. After ``coopt run`` it hands Hydra the
line without ``run`` and with the components coopt would add (:func:`hydra_line`), so Hydra
completes config groups, their options (the plugins' groups included) and the keys of the config
that line composes: ``coopt run +space=hopper trainer.<TAB>`` offers the keys of the default
trainer ``ppo``. The other commands take directories, which the shell completes as file names
when nothing is printed.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field

from coopt_core.errors import ConfigError, CooptError, unknown_name
from coopt_core.registry import Registry

FLAGS = ("-sc", "--shell-completion")
ACTIONS = ("install", "uninstall", "query")
SHELLS = ("bash", "zsh", "fish")


@dataclass(frozen=True)
class Request:
    """What ``-sc ACTION=SHELL`` asks for: ``install``, ``uninstall`` or ``query``, for one shell."""

    action: str
    shell: str


@dataclass(frozen=True)
class TypedLine:
    """A command line up to the cursor.

    Attributes:
        command: The subcommand (``run``, ``list``, ...); None while it is the word being completed.
        words: The complete words after the subcommand.
        word: The word being completed ("" at the start of a new word).
    """

    command: str | None
    words: list[str] = field(default_factory=list)
    word: str = ""


def parse_request(args: list[str]) -> Request:
    """The request of ``coopt -sc ACTION=SHELL``.

    Raises:
        ConfigError: For anything but one ``ACTION=SHELL`` argument.
        UnknownComponentError: For an unknown action or shell, with the valid ones.
    """
    if len(args) != 1 or "=" not in args[0]:
        raise ConfigError(
            f"Shell completion takes one argument ACTION=SHELL (e.g. 'coopt run -sc install=bash'), not "
            f"{' '.join(args) or 'none'}; actions: {', '.join(ACTIONS)}; shells: {', '.join(SHELLS)}."
        )
    action, _, shell = args[0].partition("=")
    if action not in ACTIONS:
        raise unknown_name("shell completion action", action, ACTIONS)
    if shell not in SHELLS:
        raise unknown_name("shell", shell, SHELLS)
    return Request(action, shell)


def typed_line(environ: Mapping[str, str] = os.environ) -> TypedLine:
    """Split the line the shell passes in ``COMP_LINE``, cut at ``COMP_POINT`` where that is given.

    The first word is the program (``coopt``, or a path to it) and is dropped.
    """
    line = environ.get("COMP_LINE", "")
    point = environ.get("COMP_POINT", "")
    if point.isdigit() and int(point) <= len(line):
        line = line[: int(point)]
    words = line.split()[1:]
    word = words.pop() if words and not line[-1].isspace() else ""
    if not words:
        return TypedLine(None, [], word)
    return TypedLine(words[0], words[1:], word)


def complete_words(line: TypedLine, commands: Iterable[str], registry: Callable[[], Registry]) -> list[str]:
    """Completions that need no Hydra: command names, and ``coopt info TYPE NAME``.

    Args:
        line: The typed line; its command is not ``run``.
        commands: The subcommand names.
        registry: Returns the plugin registry (called only where names are completed).

    Returns:
        The candidates that start with the word being completed; none where the shell should
        complete file names.
    """
    if line.command is None:
        options = list(commands)
    elif line.command == "info" and not line.words:
        options = list(registry().components)
    elif line.command == "info" and len(line.words) == 1 and line.words[0] in registry().components:
        options = registry().names(line.words[0])
    else:
        options = []
    return sorted(o for o in options if o.startswith(line.word))


def hydra_line(flags: list[str], overrides: list[str], word: str, registry: Registry) -> str:
    """The ``COMP_LINE`` for Hydra's query after ``coopt run``: the program, the flags, the overrides
    with the components :func:`~coopt_core.resolution.resolve_components` adds (as typed where they
    do not resolve: a misspelt name still leaves groups and options to complete) and the word."""
    from coopt_core.resolution import resolve_components

    try:
        resolved = resolve_components(overrides, registry)
    except CooptError:
        resolved = overrides
    return " ".join(["coopt", *flags, *resolved, word])


def format_choices(choices: list[str], shell: str) -> str:
    """Candidates as Hydra's script for ``shell`` reads them: one line for bash and zsh, one a line for fish."""
    return ("\n" if shell == "fish" else " ").join(choices)


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Keep warnings and errors off the terminal while the shell asks for completions."""
    with contextlib.redirect_stderr(io.StringIO()):
        yield
