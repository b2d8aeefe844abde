"""Reading input files with one clear error for every way it can fail."""
from __future__ import annotations

from ..errors import InputFileError


def read_bytes(name: str, what: str, size: int = -1) -> bytes:
    """The contents of ``name`` (its first ``size`` bytes when ``size >= 0``), or one
    InputFileError saying why it cannot be read."""
    try:
        with open(name, "rb") as fh:
            return fh.read(size)
    except FileNotFoundError:
        raise InputFileError(f"{name}: {what} not found") from None
    except IsADirectoryError:
        raise InputFileError(f"{name}: is a directory, not a {what}") from None
    except OSError as exc:
        raise InputFileError(f"{name}: cannot read {what} ({exc.strerror})") from None
