"""Exceptions raised by cardiokin.

Every bad input is an :class:`InputError` (also a ``ValueError``, so generic callers
can catch it), whose message names the offending array, vertex or cell.
"""

__all__ = ["CardiokinError", "DataUnavailable", "InputError", "MeshError", "SimulationError"]


class CardiokinError(Exception):
    """Base class of every error cardiokin raises on purpose."""


class InputError(CardiokinError, ValueError):
    """An argument is malformed: wrong shape, type, range or value."""


class MeshError(InputError):
    """The mesh (points, tetrahedra, surfaces) is invalid."""


class DataUnavailable(InputError):  # noqa: N818 (the name the issue gives it)
    """A data file cardiokin needs is neither in a local copy nor downloadable; the message
    says where to put it or what to set."""


class SimulationError(CardiokinError, RuntimeError):
    """The simulation could not proceed (e.g. the state became non-finite)."""
