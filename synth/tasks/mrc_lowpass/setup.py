"""Setup of the MRC low-pass design (Li et al. [1]_): the PI baseline loop, ``P_ZPET``, the
uncertainty weight and the bounds on the measured frequencies.

Measured stages
---------------
When the plant has a measurement (``[plant.measured]``, or ``kind = "frd"`` /
``"records"``), :class:`~.bounds.MeasuredBounds` evaluates ``L_s`` and ``R`` with the
measured ``P`` on the measured frequencies, worst over the uncertainty discs, and the
certificate adds ``stability_eq12_measured`` and ``robust_stability_eq18_measured``
(``fir_`` ones too) beside the model checks: the loop closed on the data, on the measured
points only.  ``[lowpass] bounds_from`` says where the LPs take their bounds: ``"model"``
(the design grid; default when there is a model), ``"measured"`` (a constraint per
measured point; default and only choice for a plant given only by its measurement) or
``"both"``.  A family of measurements (``[plant.measured] files = [...]``) gives one
:class:`~.bounds.MeasuredBounds` per member: the LPs take every member's points (the
bounds are per frequency, so one constraint per member and point keeps them LPs), and each
``_measured`` check is the worst over the members, with every member's value, margin and
worst frequency in ``where["members"]`` and the worst member named.  ``P_ZPET`` (eq. 5),
the baseline pole check and the simulations need a model:
:func:`zpetc_model` is the one place that gets it.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...filters.zpetc import ZPETC, zpetc
from ...harness import PluginLoop
from ...lti import DiscreteTF
from ...plant import design_model, measurements_of
from ...problem.controller import baseline_controller
from ...result import Check
from ..contract import baseline_loop
from .bounds import MeasuredBounds, MultiplicativeUncertainty
from .evaluate import mrc_loop
from .spec import MRCSpec

__all__ = ["Setup", "setup", "zpetc_model", "MODEL_NEEDED_FOR"]

#: What needs a model of the plant in this task (the one call of :func:`zpetc_model`).
MODEL_NEEDED_FOR = "the ZPETC inverse P_ZPET of seed 001 eq. 5"


def zpetc_model(plant):
    """``(model, fit_info)``: the parametric model the design needs (``P_ZPET``, the baseline
    poles, simulations).

    The one place of this task that asks for a model (:func:`synth.plant.design_model`): the
    plant's own, or for a measured-only plant (``kind = "frd"``) a rational fit of the data
    (``fit_info`` its order, delay and error; the design is then certified on the data).

    Parameters
    ----------
    plant : synth.plant.Plant
    """
    return design_model(plant, needed_for=MODEL_NEEDED_FOR)


@dataclass(frozen=True)
class Setup:
    """Everything derived from the problem before the filter design.

    Attributes
    ----------
    spec : MRCSpec
    model : synth.lti.DiscreteTF
        The plant's parametric model (:func:`zpetc_model`): the ZPETC inverse and the time
        simulations need it.
    controller : synth.lti.DiscreteTF
        The PI ``C(z) = kp + ki Ts/(z - 1)`` (Sec. III-C).
    loop : synth.harness.PluginLoop
        The PI baseline loop (no RC); the CRC and MRC loops are built from it
        (:func:`~.evaluate.mrc_loop`).
    baseline_check : synth.result.Check
        ``baseline_stability`` of :func:`synth.tasks.contract.baseline_loop`.
    inverse : synth.filters.zpetc.ZPETC
        ``P_ZPET`` of eq. (5) (``B_u(1)^2`` normalisation), ``m = r + n_u`` (eq. 6).
    uncertainty : MultiplicativeUncertainty
    fir : bool
        The option ``fir``: also design the general zero-phase FIR.
    measured : MeasuredBounds or None
        The bounds on the plant's measured frequencies (``None`` without a measurement);
        the first member's for a family.
    model_fit : dict or None
        The rational fit's order, delay and error when the model is a fit of the data.
    members : tuple of MeasuredBounds
        One per measurement (``()`` without one; several for a family,
        :func:`synth.plant.measurements_of`).
    """

    spec: MRCSpec
    model: DiscreteTF
    controller: DiscreteTF
    loop: PluginLoop
    baseline_check: Check
    inverse: ZPETC
    uncertainty: MultiplicativeUncertainty
    fir: bool = True
    measured: MeasuredBounds | None = None
    model_fit: dict | None = None
    members: tuple = ()

    @property
    def fs_hz(self) -> float:
        return self.spec.fs_hz

    @property
    def m(self) -> int:
        return self.inverse.m

    def omega_h(self) -> float:
        return 2.0 * np.pi * self.spec.rolloff_hz / self.fs_hz

    def hz(self, omega):
        """``omega`` in Hz.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        return np.asarray(omega) * self.fs_hz / (2.0 * np.pi)


def setup(spec: MRCSpec, *, fir: bool = True) -> Setup:
    """PI, its baseline loop and stability check (Theorem 1's assumption), ``P_ZPET``
    (eq. 5) and ``m`` (eq. 6).

    Parameters
    ----------
    spec : MRCSpec
    fir : bool, default True
        Also design the general zero-phase FIR (``False`` skips its bisection).

    Raises
    ------
    synth.ProblemError
        The PI baseline loop is unstable, or the plant has no parametric model.
    """
    ctrl, what = baseline_controller(spec.controller, spec.kp, spec.ki, spec.fs_hz,
                                     what="PI baseline loop of seed 001")
    model, model_fit = zpetc_model(spec.plant)
    loop, check = baseline_loop(model, ctrl, what=what)
    inv = zpetc(model, normalisation="dc")
    unc = MultiplicativeUncertainty(spec.r0, spec.r_inf, spec.unity_hz, spec.fs_hz)
    members = []
    unit = mrc_loop(loop, inv, [1.0], 0, inv.m, "CRC")  # q = 1: the CRC small gain / |q|
    for data in measurements_of(spec.plant):
        try:
            members.append(MeasuredBounds.build(data, ctrl, inv, unc, unit))
        except ValueError as exc:
            raise ProblemError(str(exc), key="plant") from None
    return Setup(spec=spec, model=model, controller=ctrl, loop=loop, baseline_check=check,
                 inverse=inv, uncertainty=unc, fir=bool(fir),
                 measured=members[0] if members else None, model_fit=model_fit,
                 members=tuple(members))
