"""Exceptions a user can meet. Each message is one sentence: what was wrong and what to do."""


class HypergoalError(Exception):
    """Base class of every error hypergoal raises on purpose."""

    exit_code = 1


class ConfigError(HypergoalError):
    """A config file is missing, unreadable or holds an invalid value."""


class UsageError(HypergoalError):
    """A command-line argument names something that does not exist (exit code 2)."""

    exit_code = 2
