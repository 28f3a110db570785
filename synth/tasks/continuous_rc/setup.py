"""The setup of a ``continuous_rc`` problem: its grids, measurements and simulation model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...certify.grid import verification_grid_log
from ...errors import ProblemError
from ...plant import design_model, measurements_of
from .datagrid import in_band
from .grids import design_grid
from .spec import CRCSpec

__all__ = ["SIMULATION_NEED", "Setup", "setup", "simulation_model"]


@dataclass(frozen=True)
class Setup:
    """What the design and the certificate of a ``continuous_rc`` problem start from.

    The law ``(k_i, omega_c)`` is itself designed (eq. 20), so there is no fixed baseline
    loop to check here: its stability is the ``damping_stability`` check.

    Attributes
    ----------
    spec : CRCSpec
    design_omega_rad_s : ndarray
        The log grid of eq. (22) (``band_hz``, ``design_points``); for a measured plant
        without a model its measured frequencies within ``band_hz``, a data-only family's
        nominal member's (:func:`~.grids.design_grid`).
    verification_omega_rad_s : ndarray
        The certificate's grid, 8x denser (the measured grid for a measured plant only).
    measurement : MeasuredResponse or None
        The plant's measurement within ``band_hz``: the ``_measured`` checks evaluate on
        it (``None`` for a model that was not measured).
    simulation : tuple or None
        ``(model, model_fit, why_not)`` for the time simulation, computed once here when the
        problem has an ``[evaluation]`` (:func:`simulation_model`): the plant's
        model (``model_fit = None``), or for a plant known only by its data a rational fit
        of the measurement (``model_fit`` its ``to_dict()``), or ``(None, None,
        message)`` when no fit could be made.  ``None`` without ``[evaluation]``.
    members : tuple of MeasuredResponse
        Every measurement within ``band_hz`` (``(measurement,)`` for one; a family's
        members, ``[plant.measured] files = [...]``, with ``measurement = None``).
    """

    spec: CRCSpec
    design_omega_rad_s: np.ndarray
    verification_omega_rad_s: np.ndarray
    measurement: object = None
    simulation: tuple | None = None
    members: tuple = ()

    @property
    def plant(self):
        """The continuous stage ``G(s)`` (:class:`synth.plant.Plant`)."""
        return self.spec.plant

    @property
    def has_model(self) -> bool:
        """Whether the plant has a parametric model (else it is only measured)."""
        return self.spec.plant.model is not None


#: What the time simulation needs a model for (the message of a measured plant).
SIMULATION_NEED = ("the time simulation of the digital implementation (seed 003 Sec. 5.2: "
                   "the ZOH sampling of W_r G W_a)")


def simulation_model(plant):
    """``(model, model_fit, why_not)``: the continuous model the time simulation runs on.

    The one place the simulation asks for a model (:func:`synth.plant.design_model`): the
    plant's own (``model_fit = None``), or for a plant known only by its measurement a
    rational s-domain fit of the measurement, over its ``[plant.fit] band_hz`` or all of it
    (:func:`synth.measured.fit.fit_model`; ``model_fit`` its order, error and band).  A
    measurement that cannot be fitted gives ``(None, None, message)`` and
    :func:`~.evaluate.evaluate` skips the simulation with the message.
    :func:`setup` calls it once (``Setup.simulation``); :func:`~.evaluate.evaluate` and
    :func:`~.evaluate.scan_loop` read that.

    Parameters
    ----------
    plant : synth.plant.Plant
        The continuous stage.
    """
    try:
        model, fit = design_model(plant, needed_for=SIMULATION_NEED)
    except ProblemError as exc:
        return None, None, exc.detail
    return model, fit, None


def setup(spec: CRCSpec) -> Setup:
    """The grids of ``spec`` (the task has no options; bad input fails in ``parse_spec``).

    Parameters
    ----------
    spec : CRCSpec

    Examples
    --------
    >>> from synth.problem import load_problem
    >>> from pathlib import Path
    >>> import synth
    >>> root = Path(synth.__file__).resolve().parents[1]
    >>> st = setup(load_problem(root / "problems" / "continuous_rc.toml").spec)
    >>> st.verification_omega_rad_s.size == 8 * (st.design_omega_rad_s.size - 1) + 1
    True
    """

    lo, hi = spec.band_hz
    members = tuple(in_band(x, spec.band_hz) for x in measurements_of(spec.plant))
    m = members[0] if len(members) == 1 else None
    sim = None if spec.evaluation is None else simulation_model(spec.plant)
    if spec.plant.model is None:   # only measured: design and certify on the data
        w = design_grid(spec)
        return Setup(spec, w, w, m, sim, members)
    return Setup(spec, design_grid(spec),
                 verification_grid_log(2 * np.pi * lo, 2 * np.pi * hi, spec.design_points),
                 m, sim, members)
