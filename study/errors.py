"""Exceptions for a user's mistake in how a command was called (one clear line, exit 2)."""


class UsageError(Exception):
    """A mistake in how the command was called."""
