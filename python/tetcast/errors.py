"""The exceptions tetcast raises.

Every error carries the command line's message (what ``tetcast`` prints after
``tetcast: error:``), naming the file or argument and what is wrong with it.
"""

__all__ = ["Error", "InputError", "FileError", "InternalError"]


class Error(Exception):
    """Base class of every error tetcast raises."""


class InputError(Error, ValueError):
    """Bad input: a malformed file, a bad array, an argument out of range."""


class FileError(Error, OSError):
    """A file that cannot be read or written."""


class InternalError(Error, RuntimeError):
    """A bug in tetcast (a caught panic); please report it."""
