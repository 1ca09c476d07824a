"""User-facing errors.

Every mistake a user can make on the command line or in a config (an unknown component, an
incompatible space/simulator pair, a malformed file, an out-of-range parameter) raises a
:class:`CooptError`. The CLI prints its one-paragraph message and exits with code 2, without a
traceback. Messages follow Gymnasium's style: name the bad value, list the valid options and suggest
the closest one.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class CooptError(Exception):
    """An error caused by user input; the CLI reports it in one paragraph and exits with code 2."""

    exit_code = 2


class UnknownComponentError(CooptError, KeyError):
    """A component name (space, simulator, task, ...) that no installed plugin registers."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


class IncompatibleComponentsError(CooptError):
    """Two components that cannot be combined, e.g. a simulator that does not accept a space's designs."""


class InvalidDesignError(CooptError, ValueError):
    """A design outside its design space (wrong shape, out-of-range value, NaN, ...)."""


class ConfigError(CooptError, ValueError):
    """A malformed or ill-typed configuration value, or a malformed input file."""


class UnstableSimulationError(CooptError, RuntimeError):
    """A simulation diverged in a way that cannot be handled by ending the episode."""


def shown(value: object) -> str:
    """``value`` as a user would write it in a message: numpy scalars and arrays as plain numbers
    (``nan``, ``1.5``, ``[1, 2]``, never ``np.float64(nan)``), strings quoted, everything else by ``repr``."""
    import numpy as np  # a core dependency; imported here to keep this module light to import

    if isinstance(value, np.generic):
        value = value.item()
    elif isinstance(value, np.ndarray):
        value = value.tolist()
    return repr(value)


def closest(value: str, options: Iterable[str]) -> str | None:
    """Return the option closest to ``value`` by edit similarity, or None if nothing is close."""
    matches = difflib.get_close_matches(str(value), [str(o) for o in options], n=1, cutoff=0.5)
    return matches[0] if matches else None


def did_you_mean(value: str, options: Iterable[str]) -> str:
    """Return ``' Did you mean 'x'?'`` for the closest option, or an empty string."""
    best = closest(value, options)
    return f" Did you mean '{best}'?" if best is not None else ""


def unknown_name(what: str, value: str, options: Iterable[str], hint: str = "") -> UnknownComponentError:
    """Build the standard error for an unknown name.

    Args:
        what: What the name refers to, e.g. ``"design space"``.
        value: The name the user gave.
        options: The valid names.
        hint: An optional sentence appended to the message.

    Returns:
        An :class:`UnknownComponentError` ready to raise.
    """
    opts = sorted(set(str(o) for o in options))
    listing = ", ".join(f"'{o}'" for o in opts) if opts else "(none installed)"
    msg = f"Unknown {what} '{value}'.{did_you_mean(value, opts)} Valid options: {listing}."
    if hint:
        msg += " " + hint
    return UnknownComponentError(msg)
