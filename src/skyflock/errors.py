"""Errors that reach the user as one clear line.

A :class:`UserError` is a failure that is the user's to fix (a scenario value, a path that
cannot be used): the CLI prints it as one line and exits with code 2 (``--debug`` adds the
traceback). Every other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

from pathlib import Path


class UserError(Exception):
    """Base of the errors the user can fix; the message is one line."""


class ConfigError(UserError, ValueError):
    """A scenario value is invalid.

    The message names the field (dotted path), the value given and what is allowed,
    so the CLI can print it as one line and exit with code 2.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}: got {value!r}; allowed: {allowed}")


class RunError(UserError):
    """A run stopped: a drone's state or command turned non-finite, or an outside
    controller's code raised. The message is one line naming the controller (and its file),
    the drone and the simulated time; what was recorded until then is kept."""


class FileError(UserError, OSError):
    """A path the user gave cannot be used: it is missing, unreadable, unwritable, full, or
    not the kind of file that was asked for. The message names the path and the cause."""

    def __init__(self, path: str | Path, cause: str):
        self.path = str(path)
        self.cause = cause
        super().__init__(f"{self.path}: {cause}")

    def __str__(self) -> str:
        return f"{self.path}: {self.cause}"
