"""Result objects: :class:`Check`, :class:`Certificate`, :class:`Design`.

Every design returns one :class:`Design` whose ``status`` uses a fixed
vocabulary (as cvxpy's ``settings.py``), a ``success`` flag (as
python-control's ``OptimalControlResult``), the designed values, the
certificate, and the evaluation.  ``to_dict()`` gives plain JSON types:
it is the stable interface of ``synth design --json`` and ``synth batch``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._version import __version__

__all__ = ["STATUSES", "Check", "Certificate", "Design", "Status", "to_jsonable"]

#: The status vocabulary of every design.
#: ``solver_error``: a solver stopped without an answer; ``error``: the run crashed (a bug).
STATUSES = ("optimal", "optimal_inaccurate", "infeasible", "unbounded", "solver_error",
            "error")
SUCCESS = ("optimal", "optimal_inaccurate")


def to_jsonable(obj):
    """Convert numpy scalars/arrays, tuples and non-finite floats to plain JSON types.

    Non-finite floats become ``None`` (JSON has no NaN); complex numbers become
    ``{"re": .., "im": ..}``.

    Parameters
    ----------
    obj : object
        A dict, list, tuple, numpy array or scalar, number, string, None, or an object with
        ``to_dict()``.

    Examples
    --------
    >>> to_jsonable({"a": np.arange(3), "b": np.float64(np.inf), "c": (1, 2.5)})
    {'a': [0, 1, 2], 'b': None, 'c': [1, 2.5]}
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return {"re": to_jsonable(obj.real), "im": to_jsonable(obj.imag)}
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    raise TypeError(f"cannot convert {type(obj).__name__} to JSON")


class Status:
    """A ``status`` of :data:`STATUSES`, checked on construction, and its ``success`` flag.

    Mixed into the dataclasses that carry a design status (:class:`Design`,
    :class:`synth.tasks.contract.Solution`).
    """

    status: str

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status: expected one of {STATUSES}, got {self.status!r}")

    @property
    def success(self) -> bool:
        """True for ``optimal`` and ``optimal_inaccurate``."""
        return self.status in SUCCESS


@dataclass(frozen=True)
class Check:
    """One certificate condition ``value <= bound`` evaluated on a verification grid.

    Attributes
    ----------
    name : str
        Short identifier, e.g. ``"small_gain"``, ``"rc_stability"``.
    value : float
        Worst (largest) value of the small-gain quantity on the grid.
    bound : float
        The bound it must stay below.
    worst_frequency_hz : float or None
        Where the worst value occurs.
    grid_points : int
        Number of grid points evaluated (frequency x parameter).
    description : str
        The condition in words, with its seed equation.
    where : dict
        Other coordinates of the worst point (e.g. ``{"d": 0.37}``).
    grid_value : float or None
        A continuum check (:func:`synth.certify.continuum.continuum_check`): the maximum on the
        grid, before the local refinement that gave ``value``.
    bound_between_points : float or None
        A continuum check: how far the function can rise above the grid maximum between
        neighbouring grid points (a slope bound from the rational function's coefficients).
    proven : bool or None
        ``None``: sampled only (the condition holds where it was evaluated);
        ``True``/``False``: whether ``grid_value + bound_between_points < bound``, i.e. the
        condition holds over the whole band.  A check with ``proven = False`` fails.
    """

    name: str
    value: float
    bound: float
    worst_frequency_hz: float | None
    grid_points: int
    description: str = ""
    where: dict = field(default_factory=dict)
    grid_value: float | None = None
    bound_between_points: float | None = None
    proven: bool | None = None

    @property
    def margin(self) -> float:
        """``bound - value`` (positive when the condition holds)."""
        return float(self.bound - self.value)

    @property
    def passed(self) -> bool:
        """Finite, below the bound, and -- for a continuum check -- proven between points."""
        return bool(np.isfinite(self.value) and self.margin > 0 and self.proven is not False)

    @property
    def coverage(self) -> str:
        """``"continuum"`` (a between-points bound was computed) or ``"sampled"``."""
        return "sampled" if self.proven is None else "continuum"

    def to_dict(self) -> dict:
        d = {
            "name": self.name, "value": float(self.value), "bound": float(self.bound),
            "margin": self.margin, "passed": self.passed,
            "worst_frequency_hz": self.worst_frequency_hz, "grid_points": int(self.grid_points),
            "description": self.description, "where": self.where, "coverage": self.coverage,
        }
        if self.proven is not None:
            d.update(grid_value=self.grid_value, bound_between_points=self.bound_between_points,
                     proven=self.proven)
        return to_jsonable(d)

    @classmethod
    def from_dict(cls, d: dict) -> Check:
        """The :class:`Check` of a :meth:`to_dict` form (a ``None`` value is infinite).

        Parameters
        ----------
        d : dict
            From :meth:`to_dict` (or its JSON).
        """
        return cls(name=d["name"], value=d["value"] if d["value"] is not None else math.inf,
                   bound=d["bound"], worst_frequency_hz=d.get("worst_frequency_hz"),
                   grid_points=d["grid_points"], description=d.get("description", ""),
                   where=d.get("where") or {}, grid_value=d.get("grid_value"),
                   bound_between_points=d.get("bound_between_points"),
                   proven=d.get("proven"))


@dataclass(frozen=True)
class Certificate:
    """A list of :class:`Check` s; ``passed`` when every margin is positive."""

    checks: tuple[Check, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "checks", tuple(self.checks))

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)

    @property
    def worst_margin(self) -> float:
        return min((c.margin for c in self.checks), default=math.nan)

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check named {name!r}; have {[c.name for c in self.checks]}")

    def to_dict(self) -> dict:
        return {"passed": self.passed, "worst_margin": to_jsonable(self.worst_margin),
                "checks": [c.to_dict() for c in self.checks]}

    @classmethod
    def from_dict(cls, d: dict) -> Certificate:
        """The :class:`Certificate` of a :meth:`to_dict` form.

        Parameters
        ----------
        d : dict
            From :meth:`to_dict` (or its JSON).
        """
        return cls(tuple(Check.from_dict(c) for c in d.get("checks", [])))


@dataclass
class Design(Status):
    """The result of :func:`synth.synthesize`.

    Attributes
    ----------
    task, method, solver : str
    status : str
        One of :data:`STATUSES`.
    objective : float or None
        The task's objective at the optimum (``None`` when infeasible).
    solve_seconds : float
        Wall time of the design step (all solves).
    values : dict
        The designed values: the ``design`` section of :meth:`to_dict`.
    certificate : Certificate
    evaluation : dict
        Frequency-domain and simulated performance (``{}`` when not evaluated, or when the
        problem asks for nothing to evaluate).
    evaluated : bool
        Whether the evaluation was asked for (``synth batch`` reuses a stored result for a
        request with evaluation only when it was).
    problem : synth.problem.Problem
    message : str
        Explanation of a non-optimal status, or notes.
    artifacts : dict
        Non-JSON objects kept for plotting and further analysis (arrays, filters).
    plotter : callable, optional
        The task's ``plot(design, **kwargs)``, set by :func:`synth.tasks.runner.assemble`.
    """

    task: str
    method: str
    solver: str | None
    status: str
    objective: float | None
    solve_seconds: float
    values: dict
    certificate: Certificate
    problem: Any
    evaluation: dict = field(default_factory=dict)
    evaluated: bool = False
    message: str = ""
    artifacts: dict = field(default_factory=dict, repr=False)
    plotter: Callable | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """Plain-JSON view: the stable output interface."""
        p = self.problem
        return to_jsonable({
            "synth_version": __version__,
            "problem": {"name": p.name, "task": p.task, "source": p.source,
                        "digest": p.digest, "raw": p.raw,
                        "data_files": [list(f) for f in getattr(p, "data_files", ())],
                        "notes": list(getattr(p, "notes", ()))},
            "task": self.task,
            "method": self.method,
            "solver": self.solver,
            "status": self.status,
            "success": self.success,
            "message": self.message,
            "objective": self.objective,
            "solve_seconds": self.solve_seconds,
            "design": self.values,
            "certificate": self.certificate.to_dict(),
            "evaluation": self.evaluation,
            "evaluated": self.evaluated,
        })

    def plot(self, **kwargs):
        """Draw the task's figures; returns the matplotlib ``Figure``.

        Parameters
        ----------
        **kwargs
            Passed to the task's ``plot(design, **kwargs)``.
        """
        if self.plotter is None:
            raise ValueError(f"this Design of task {self.task!r} was built without its task's "
                             "plot function (plotter); build it through synth.synthesize")
        return self.plotter(self, **kwargs)
