"""Exceptions raised by synth.

Two kinds of failure reach the user as exceptions:

* :class:`ProblemError` -- the problem description is wrong (a bad problem
  file, a bad keyword, an unstable baseline loop).  The message names the
  file, the key path, what was expected and what came.
* :class:`SynthesisError` -- a solver crashed.  The message names the solver
  and suggests another.

An *infeasible* design is not an exception: it is a status on the
:class:`~synth.result.Design` (see :mod:`synth.solve`).
"""

from __future__ import annotations

__all__ = ["ProblemError", "SynthesisError"]


class ProblemError(ValueError):
    """A problem description is invalid.

    Parameters
    ----------
    message : str
        What was expected and what came.
    source : str, optional
        The file (or ``"<dict>"``) the problem came from.
    key : str, optional
        Dotted key path inside the problem, e.g. ``"filter.bands"``.

    Examples
    --------
    >>> err = ProblemError("expected a positive number, got -1", source="a.toml", key="plant.fs_hz")
    >>> str(err)
    'a.toml: plant.fs_hz: expected a positive number, got -1'
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        self.source = source
        self.key = key
        self.detail = message
        prefix = ""
        if source:
            prefix += f"{source}: "
        if key:
            prefix += f"{key}: "
        super().__init__(prefix + message)

    def at(self, source: str | None) -> ProblemError:
        """This error with ``source`` as its file when it names none yet (raised by code
        that sees a parsed specification, not the file).

        >>> str(ProblemError("unstable", key="controller").at("a.toml"))
        'a.toml: controller: unstable'

        Parameters
        ----------
        source : str or None
            The problem file's path.
        """
        if self.source or not source:
            return self
        return ProblemError(self.detail, source=source, key=self.key)


class SynthesisError(RuntimeError):
    """A solver failed to return a usable answer (crash, not infeasibility)."""
