"""Exceptions raised by naogait.

Every error naogait raises on bad input derives from :class:`NaogaitError`, so callers can
catch one type. Subclasses say which boundary refused the input.
"""


class NaogaitError(Exception):
    """Base class of all naogait errors."""


class ModelDataError(NaogaitError):
    """The NAO data file is malformed: a missing key, a wrong shape or a non-finite number."""


class InvalidInput(NaogaitError, ValueError):
    """An argument at a public boundary is malformed (wrong shape, non-finite, unknown name)."""


class InvalidCommand(InvalidInput):
    """A walk command was refused (non-finite values); the previous command stays in force."""


class InvalidTarget(InvalidInput):
    """An inverse-kinematics target is malformed (non-finite or wrong shape)."""


class StageGraphError(NaogaitError):
    """The stages of a control cycle do not form a graph: a missing provider, two, or a cycle."""


class ProtocolError(NaogaitError):
    """A message from a robot backend is malformed (wrong size, missing key, wrong length)."""
