"""Exceptions with messages meant for a researcher, not a stack trace.

Every error a user can cause derives from :class:`ShearnetError`; the CLI prints its
message and exits with status 2 (74 for a failed write of the run file; see
``docs/reliability.md``).
"""
from __future__ import annotations

import difflib
import sys
from collections.abc import Callable, Iterable


class ShearnetError(Exception):
    """Base class: the message names the problem and, where possible, the fix."""

    exit_code = 2


class ConfigError(ShearnetError, ValueError):
    """Bad configuration: unknown key, wrong type, value out of range."""


class InputFileError(ShearnetError, ValueError):
    """A configuration / parameter / data file that cannot be read as what it claims."""


class PluginError(ShearnetError, LookupError):
    """Unknown model or backend name, or two plugins claiming one name."""


class SolverError(ShearnetError, RuntimeError):
    """The linear solve did not converge or the residual check failed."""


class InstabilityError(ShearnetError, RuntimeError):
    """The integration became unstable (NaN, overlap beyond the limit, ...)."""


class OutputError(ShearnetError, OSError):
    """The output file exists, is locked by another writer, or is incompatible."""


class WriteFailedError(OutputError):
    """Writing the run file failed during a run (disk full, file removed, I/O error): the
    message names the file, the strain and what the file still holds; exit status 74
    (EX_IOERR), so a batch script can tell it from bad input."""

    exit_code = 74


class NotComputedError(ShearnetError, AttributeError):
    """A result property was read before ``compute()`` was called."""


def run_subcommand(name: str, body: Callable, args) -> int:
    """Run a subcommand's ``body(args)``; a :class:`ShearnetError` becomes one line
    ``shearnet NAME: error: ...`` on stderr and the error's exit status."""
    try:
        return body(args)
    except ShearnetError as exc:
        print(f"shearnet {name}: error: {exc}", file=sys.stderr)
        return exc.exit_code


def suggest(word: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest choice, or ``""``."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
