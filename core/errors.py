"""Errors that the command line turns into one line and exit code 2."""
from core.lens.base import LensSpecError


class UsageError(ValueError):
    """Bad input from the user (one-line message)."""


#: exceptions the CLI reports as ``error: <message>`` with exit code 2
USER_ERRORS = (UsageError, LensSpecError)
