"""The plant interface: what every task may ask of a stage.

A task reads its plant through four things only:

``frequency_response(omega)``
    The complex response on any grid (``omega`` in rad/sample for a discrete plant,
    rad/s for a continuous one); shape ``omega.shape`` for SISO, ``(len(omega), out, in)``
    for MIMO.
``fs_hz``
    The sampling rate of a discrete plant, ``None`` for a continuous one.
``model``
    A parametric model (:class:`~synth.lti.DiscreteTF` / :class:`~synth.lti.ContinuousTF`,
    or an object a task documents) or ``None`` when the plant is only *measured*.
    Everything that needs polynomials (a ZPETC inverse, closed-loop poles, a time
    simulation) asks for it through :func:`design_model` (a measured-only plant gets a
    rational fit of its data, :func:`synth.measured.fit.fit_model`) or, where a fit will
    not do, :func:`require_model` (a :class:`ProblemError` for a measured-only plant).
``measurement``
    The measured frequency response (:class:`~synth.measured.response.MeasuredResponse`)
    or ``None`` for a model that was not measured.  A measurement is known only on its
    own grid, ``plant.measurement.omega``: certificates on data evaluate there.

Three kinds of plant implement the interface:

==============================  ========  ==========================  ===============
plant                           model     ``frequency_response``      ``measurement``
==============================  ========  ==========================  ===============
a model (``DiscreteTF``, ...)   itself    any grid                    ``None``
``MeasuredResponse``            ``None``  its measured grid only      itself
:class:`ModelWithMeasurement`   model's   any grid (the model's)      the data
:class:`MeasuredFamily`         ``None``  nominal member's grid only  refused (family)
==============================  ========  ==========================  ===============

A *family* (several measurements of the stage: ``[plant.measured] files = [...]`` under a
model, or ``[plant] kind = "frd"`` with ``files = [...]`` and no model) is read through
:func:`measurements_of`; its ``measurement`` is refused so that no task certifies only
the first member.

:class:`~synth.lti.DiscreteTF` and :class:`~synth.lti.ContinuousTF` implement the interface
(their ``model`` is themselves). What each task needs beyond the frequency response:

=================  ==========================================================================
task               needs a model for
=================  ==========================================================================
``vfd``            the ZPETC inverse of the baseline closed loop (seed 000 eq. 17-18), poles
``mrc_lowpass``    the ZPETC inverse of the plant (seed 001 eq. 4-6), poles
``continuous_rc``  the time simulation of the digital implementation only
``fir_inverse``    nothing: the design is model-less (seed 004); the stand-in plant is
                   simulated to produce the identification records
``compose``        whatever its parts need (ZPETC, the time simulation)
=================  ==========================================================================

How "needs a model" is answered (:func:`design_model`):

==============================  ===========================================================
plant                           ``design_model(plant, needed_for=...)`` returns
==============================  ===========================================================
has a model                     ``(plant.model, None)``
measured only (SISO)            ``(fit.model, fit_info)``: the rational fit of the data
                                (:func:`~synth.measured.fit.fit_model` with the plant's
                                ``fit_options``, ``[plant.fit]``), ``fit_info`` its
                                ``to_dict()`` with ``needed_for`` and a ``note``; a design on
                                it is certified on the data (the ``..._measured`` checks)
a measured family only (SISO)   the fit of the member nearest the family's mean response
                                (the first if the grids differ), named in
                                ``fit_info["fitted_member"]``; certified on every member
neither (or a MIMO measurement) :class:`ProblemError`, as :func:`require_model`
==============================  ===========================================================

A certificate evaluated on a measured response says nothing between the measured
points or outside the measured band (docs/design-notes.md).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import ProblemError
from .measured.family import (
    MeasuredFamily,
    measurement_of,
    measurements_of,
    nominal_member,
    refuse_family,
)
from .measured.fit import fit_model

__all__ = ["MeasuredFamily", "ModelWithMeasurement", "Plant", "design_model", "measurement_of",
           "measurements_of", "require_model"]

# What a plant must have for require_model; ``measurement`` is read with a default
# (measurement_of) so that plant objects written before it existed keep working.
_ESSENTIAL = ("frequency_response", "fs_hz", "model")


@runtime_checkable
class Plant(Protocol):
    """A stage as every task sees it (see the module docstring).

    Examples
    --------
    >>> from synth.lti import DiscreteTF
    >>> p = DiscreteTF([0.5], [1.0, -0.5], 50e3)
    >>> isinstance(p, Plant), p.fs_hz, p.model is p, p.measurement
    (True, 50000.0, True, None)
    """

    @property
    def fs_hz(self) -> float | None: ...

    @property
    def model(self) -> Any | None: ...

    @property
    def measurement(self) -> Any | None: ...

    def frequency_response(self, omega) -> np.ndarray: ...


def require_model(plant, *, needed_for: str, key: str = "plant"):
    """The plant's parametric model, or a :class:`ProblemError` saying why one is needed.

    Parameters
    ----------
    plant : Plant
    needed_for : str
        What needs the model, in words ("the ZPETC inverse of seed 000 eq. 18").
    key : str
        The problem-file key of the plant, for the message.

    Examples
    --------
    >>> from synth.lti import DiscreteTF
    >>> p = DiscreteTF([0.5], [1.0, -0.5], 50e3)
    >>> require_model(p, needed_for="a ZPETC inverse") is p
    True
    """
    if not all(hasattr(plant, name) for name in _ESSENTIAL):
        raise ProblemError(f"expected a plant with frequency_response, fs_hz and model, got "
                           f"{type(plant).__name__}", key=key)
    model = plant.model
    if model is None:
        raise ProblemError(f"{needed_for} needs a parametric model of the plant, but this plant "
                           "is a measured frequency response only; give the model keys (num/den "
                           "or factors) with the measurement beside them", key=key)
    return model


def design_model(plant, *, needed_for: str, order: int | None = None, key: str = "plant",
                 **fit_options):
    """The model a design uses: the plant's own, else a rational fit of its measurement.

    Parameters
    ----------
    plant : Plant
    needed_for : str
        What needs the model, in words (for the note and the error message).
    order : int, optional
        The fit's order (``None``: the plant's ``fit_options["order"]`` if it has one, else
        selected, :func:`synth.measured.fit.fit_model`).
    key : str
        The problem-file key of the plant, for messages.
    **fit_options
        Passed to :func:`~synth.measured.fit.fit_model` (``band_hz``, ``max_order``, ...),
        over the plant's own ``fit_options`` (a problem file's ``[plant.fit]``): a key
        given here wins, the others are the plant's.

    Returns
    -------
    model : DiscreteTF or ContinuousTF
    fit_info : dict or None
        ``None`` when the plant has a model; else the fit's ``to_dict()`` plus
        ``needed_for`` and ``note``; for a family known only by its data
        (:class:`~synth.measured.family.MeasuredFamily`) the member nearest the family's
        mean response is fitted (:func:`~synth.measured.family.nominal_member`) and
        ``fitted_member`` says which (``index`` from 1, ``source``, ``why``,
        ``relative_distance_to_mean``).

    Raises
    ------
    ProblemError
        No model and no measurement (:func:`require_model`'s message), or a measurement
        that cannot be fitted (MIMO, too few points).

    Examples
    --------
    >>> import numpy as np
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> g = DiscreteTF([0.5], [1.0, -0.5], 1000.0)
    >>> design_model(g, needed_for="a ZPETC inverse") == (g, None)
    True
    >>> f = np.linspace(0.0, 500.0, 51)
    >>> m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f / 1000.0), fs_hz=1000.0)
    >>> model, info = design_model(m, needed_for="a ZPETC inverse")
    >>> bool(np.allclose(model.den, g.den)), info["order"], info["delay"]
    (True, 1, 0)
    >>> pinned = MeasuredResponse(m.frequency_hz, m.H, fs_hz=1000.0, fit_options={"order": 1})
    >>> design_model(pinned, needed_for="a ZPETC inverse")[1]["criterion"]
    'given'
    """
    model = getattr(plant, "model", None)
    if model is not None:
        return require_model(plant, needed_for=needed_for, key=key), None
    members = measurements_of(plant)
    if not members:
        return require_model(plant, needed_for=needed_for, key=key), None
    k, why, distances = nominal_member(members)
    fit = _fit_member(plant, members[k], needed_for=needed_for, order=order, key=key,
                      fit_options=fit_options)
    return fit.model, _fit_info(fit, members, k, why, distances, needed_for=needed_for)


def _fit_member(plant, member, *, needed_for: str, order: int | None, key: str,
                fit_options: dict):
    """The rational fit of ``member`` with the plant's ``fit_options`` under the given ones."""
    options = {**getattr(plant, "fit_options", {}), **fit_options}
    if order is not None:
        options["order"] = order
    try:
        return fit_model(member, **options)
    except ProblemError as exc:
        raise ProblemError(f"{needed_for} needs a model; fitting one to the measured "
                           f"response failed: {exc}", key=key) from None


def _fit_info(fit, members, k: int, why: str, distances, *, needed_for: str) -> dict:
    """The fit's ``to_dict()`` with ``needed_for``, ``fitted_member`` (a family) and ``note``."""
    lo, hi = fit.band_hz
    info = fit.to_dict()
    info["needed_for"] = needed_for
    fitted = "a rational fit"
    if len(members) > 1:  # a family known only by its data: one member is fitted
        info["fitted_member"] = {"index": k + 1, "source": members[k].source, "why": why,
                                 "relative_distance_to_mean": distances}
        fitted = (f"a rational fit of member {k + 1} of {len(members)} ({members[k].source}; "
                  f"{why})")
    info["note"] = (f"{needed_for}: the plant is measured only; the design uses {fitted} of "
                    f"order {fit.order} (delay {fit.delay}) with relative error max "
                    f"{fit.fit_error['max']:.3g}, rms {fit.fit_error['rms']:.3g} over "
                    f"{lo:g}..{hi:g} Hz ({fit.criterion}); certify the design on the data")
    return info


class ModelWithMeasurement:
    """A parametric model with a measurement (or a family of them) of the same stage beside it.

    ``frequency_response``, ``fs_hz`` and ``model`` are the model's (so every design that
    needs polynomials works as on the model alone); ``measurement`` is the data, for the
    certificates on data.  With several measurements (a *family*, ``[plant.measured] files
    = [...]``) ``measurements`` holds them all; ``measurement`` is then refused (a
    :class:`ProblemError`), so that a task that certifies one measurement never silently
    certifies only the first member: tasks that design for a family iterate
    :func:`measurements_of` (``mrc_lowpass``, ``vfd``, ``compose``), and :meth:`member`
    gives the plant with one member for the others.

    Parameters
    ----------
    model : Plant
        A model (its ``model`` is not ``None``).
    measurement : MeasuredResponse or sequence of MeasuredResponse
        Measured at the model's sampling rate (discrete model), or in continuous time
        (``fs_hz = None``) for a continuous model; a sequence is a family (at least one).

    Raises
    ------
    ValueError
        A model without polynomials, or a measurement at another sampling rate.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> g = DiscreteTF([0.5], [1.0, -0.5], 1000.0)
    >>> m = MeasuredResponse([0.0, 250.0], g.frequency_response([0.0, np.pi / 2]), fs_hz=1000.0)
    >>> p = ModelWithMeasurement(g, m)
    >>> p.model is g, p.measurement is m, p.fs_hz, isinstance(p, Plant)
    (True, True, 1000.0, True)
    >>> bool(np.allclose(p.frequency_response(m.omega), m.H))
    True
    """

    __slots__ = ("_model", "_members")

    def __init__(self, model, measurement):
        if getattr(model, "model", None) is None:
            raise ValueError("model: expected a parametric model (its .model is None)")
        members = tuple(measurement) if isinstance(measurement, list | tuple) else (measurement,)
        if not members:
            raise ValueError("measurement: expected at least one MeasuredResponse")
        for k, m in enumerate(members):
            which = "measurement" if len(members) == 1 else f"measurement {k + 1}"
            if getattr(m, "model", "x") is not None or not hasattr(m, "omega"):
                raise ValueError(f"{which}: expected a MeasuredResponse, got "
                                 f"{type(m).__name__}")
            fm, fd = model.fs_hz, m.fs_hz
            if (fm is None) != (fd is None) or (fm is not None and not np.isclose(fm, fd)):
                def rate(f):
                    return "continuous time" if f is None else f"fs = {f:g} Hz"
                raise ValueError(f"{which}: measured in {rate(fd)} but the model is in "
                                 f"{rate(fm)}; measure at the model's rate")
        self._model = model
        self._members = members

    @property
    def model(self):
        """The parametric model's own ``model``."""
        return self._model.model

    @property
    def measurement(self):
        """The measured response (refused for a family: :attr:`measurements`)."""
        if len(self._members) > 1:
            raise refuse_family(self._members, "plant.measured.files")
        return self._members[0]

    @property
    def measurements(self) -> tuple:
        """Every measurement: one, or a family's members in file order."""
        return self._members

    def member(self, k: int) -> ModelWithMeasurement:
        """The model with the ``k``-th measurement alone."""
        return ModelWithMeasurement(self._model, self._members[k])

    @property
    def fs_hz(self) -> float | None:
        return self._model.fs_hz

    def frequency_response(self, omega) -> np.ndarray:
        """The model's response on any grid."""
        return self._model.frequency_response(omega)

    def __repr__(self) -> str:
        data = self._members[0] if len(self._members) == 1 else list(self._members)
        return f"ModelWithMeasurement({self._model!r}, {data!r})"
