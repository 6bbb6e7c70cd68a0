"""Exceptions that name what is wrong: the file, key, field, step or row."""


class ShipFileError(ValueError):
    """A ship data file is malformed: names the file and the key."""


class StateError(ValueError):
    """An initial state is unusable: names the field."""


class NonFiniteRolloutError(FloatingPointError):
    """A rollout produced NaN or inf: names the first step and fields."""

    def __init__(self, message, step=None, fields=()):
        super().__init__(message)
        self.step = step
        self.fields = tuple(fields)


class TrialLogError(ValueError):
    """A trial log is malformed: names the file, column and row."""
