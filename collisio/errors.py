"""Exceptions for user mistakes.

Every subclass of :class:`CollisioError` is a *user* error: the CLI prints its
message as one line and exits with code 2 (``--debug`` shows the traceback).
Messages say where (file, line or frame), what is wrong, and what to do.
"""

from __future__ import annotations


class CollisioError(Exception):
    """Base class of every error caused by bad input or bad parameters."""


class DumpFormatError(CollisioError, ValueError):
    """A dump file is malformed.

    Parameters
    ----------
    path : str
        The file.
    line : int or None
        1-based line number of the offending line, if known.
    message : str
        What is wrong and what to do.
    """

    def __init__(self, path: str, line: int | None, message: str) -> None:
        self.path = str(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class SidecarError(CollisioError):
    """A run sidecar (``run.json``) is missing, incomplete or inconsistent."""


class ParameterError(CollisioError, ValueError):
    """A parameter given by the user is out of range or inconsistent."""


class SimulationError(CollisioError):
    """LIGGGHTS failed, or is not installed; the message carries its own error text."""


class StoreError(CollisioError):
    """The event store is locked by another writer, corrupt, or from other inputs."""
