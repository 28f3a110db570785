"""The frequency grids of eq. (22) and the loop's responses on them (Eielsen et al. [1]_).

:func:`design_grid` is where the ``W_T`` fit is made, :func:`rc_grid` the responses of the
tuned law there (:class:`~.rcfit.RCGrid`: ``T-bar``, ``S-bar``, ``w_G``, ``Q``), and
:func:`fit_grid` the points of the fit itself, with the members of a family of
measurements.  The design, the certificate, the evaluation and the plot read them.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

import numpy as np

from .damping import loop_responses
from .datagrid import in_band, nominal_measurement, on_grid
from .measured import disc_rc_grid
from .rcfit import RCGrid
from .spec import CRCSpec

__all__ = ["design_grid", "fit_grid", "rc_grid"]


def design_grid(spec: CRCSpec) -> np.ndarray:
    """The grid of eq. (22): ``design_points`` log-spaced over ``band_hz`` (rad/s), or the
    measured frequencies within ``band_hz`` of a plant that is only measured.

    A family known only by its data: its nominal member's measured frequencies
    (:func:`.datagrid.nominal_measurement`).  A plant without a model is known only at
    measured points, and the loop formulas on this grid (:func:`rc_grid`, the evaluation's
    ``J_T`` curve) read the plant's response, which for a family is the nominal member's
    on its own grid (:class:`~synth.measured.family.MeasuredFamily`); the member the
    simulation's model is fitted to (:func:`synth.plant.design_model`) is the same one.
    The other members enter the fit on their own points (:func:`fit_grid`), so their
    grids may differ from it.

    Parameters
    ----------
    spec : CRCSpec
    """
    lo, hi = spec.band_hz
    if spec.plant.model is None:
        return in_band(nominal_measurement(spec.plant), spec.band_hz).omega
    return 2 * np.pi * np.geomspace(lo, hi, spec.design_points)


def rc_grid(spec: CRCSpec, k_i: float, omega_c_rad_s: float, omega_rad_s,
            omega_Q_rad_s: float | None = None) -> RCGrid:
    """Responses of eq. (22) on ``omega_rad_s`` for the tuned law.

    A measured plant without a model: ``omega_rad_s`` is a subset of its measured grid.

    Parameters
    ----------
    spec : CRCSpec
    k_i : float
        The law's integral gain.
    omega_c_rad_s : float
        The filters' cutoff (rad/s).
    omega_rad_s : array_like
        The grid (rad/s).
    omega_Q_rad_s : float, optional
        Cutoff of ``Q`` (rad/s); default ``2 pi q_cutoff_hz``.
    """
    t, s = loop_responses(on_grid(spec.plant, omega_rad_s), spec.law, spec.kp, k_i,
                          spec.filter_order, omega_c_rad_s, omega_rad_s)
    wq = 2 * np.pi * spec.q_cutoff_hz if omega_Q_rad_s is None else omega_Q_rad_s
    return RCGrid.build(omega_rad_s, t, s, spec.uncertainty.response(omega_rad_s),
                        spec.q_order, wq)


def fit_grid(setup, k_i: float, omega_c_rad_s: float, omega_rad_s,
             omega_Q_rad_s: float | None = None) -> RCGrid:
    """The points of the J_T fit: :func:`rc_grid` on ``omega_rad_s``, and for a family of
    measurements every member's measured points too, worst over each disc
    (:func:`.measured.disc_rc_grid`; a constraint per member and point).

    Parameters
    ----------
    setup : synth.tasks.continuous_rc.setup.Setup
        Its ``spec`` and ``members``.
    """
    spec = setup.spec
    grid = rc_grid(spec, k_i, omega_c_rad_s, omega_rad_s, omega_Q_rad_s)
    if len(setup.members) < 2:
        return grid
    wq = 2 * np.pi * spec.q_cutoff_hz if omega_Q_rad_s is None else omega_Q_rad_s
    return RCGrid.stack([grid] + [disc_rc_grid(spec, k_i, omega_c_rad_s, m, wq)
                                  for m in setup.members])
