"""Typed errors. The library raises them; the CLI turns each into one line and an exit code."""


class ArenaError(Exception):
    """Base class: the message is the one line a user sees."""

    exit_code = 1


class UsageError(ArenaError):
    """A bad option value or a spec that does not parse (exit 2)."""

    exit_code = 2


class MapError(UsageError):
    """A map file that breaks docs/rules.md section 1."""


class UnknownMapError(MapError, KeyError):
    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class SpecError(UsageError):
    """A policy spec or policy option that does not parse."""


class UnknownPolicyError(SpecError, KeyError):
    def __str__(self) -> str:
        return str(self.args[0])


class PolicyFailure(ArenaError):
    """A policy raised or returned bad actions during a match."""


class CheckpointError(UsageError):
    """A checkpoint that is missing, malformed or unsafe."""


class RunDirError(UsageError):
    """An output folder that cannot be used, or a run that cannot be resumed."""


class ArenaWarning(UserWarning):
    """Something a user should know that does not stop the command (the CLI prints one line)."""
