"""Errors a user can fix: the CLI prints them on one line and exits with code 2."""


class UsageError(Exception):
    """Bad input (an option, a file, a gait); the message names what is wrong."""
