"""Task ``fir_inverse``: model-less MIMO FIR inverse feedforward (Omidbeike et al. [1]_).

The pipeline:

1. identification (Sec. IV, :func:`.setup.setup`): one white-noise experiment per input
   simulated on the documented 3x3 stand-in plant (:mod:`.mimo_stage`, :mod:`.experiment`;
   [1]_ publishes no model) or measured records, ETFE with Welch averaging on 4001
   frequency samples (eq. 4-6, :func:`synth.measured.identify.etfe`, which reads records only);
2. per-frequency inverse ``H(k) = G_hat(k)^-1`` (eq. 7) with condition numbers,
   regularised above ``identification.cond_max`` (with a warning);
3. the least-squares FIR fit of each element, ``p`` taps, delay ``q`` by eq. (9),
   ``W(k) = 1`` (eq. 8-11), or -- beyond [1]_ -- the joint fit of the product
   ``sum_k ||G_hat(k) F(k) - I e^{-j w_k q}||_F^2``; optional tap-energy regulariser
   and piecewise-constant weights ``W(k)`` (``filter.weight_bands``);
4. windowing (eq. 12-16): Hann by default, ``"none"``, or any scipy window;
5. evaluation on the true stand-in plant: diagonal error and cross-coupling
   reduction of ``G F``, and 20 Hz triangle tracking open loop vs feedforward
   (Table I, Fig. 6).

Methods
-------
``"cvxpy"``
    The least squares as a (QR-/Cholesky-compressed) CVXPY problem, solved through
    :func:`synth.solve.solve` (Clarabel by default).
``"closed_form"``
    Householder QR of the stacked system (element-wise), or Cholesky with one
    refinement step on the true residual (joint).

Options (:data:`.setup.OPTIONS`, keyword-only, passed to :func:`.setup.setup`)
-----------------------------------------------------------------------------
``fit`` (``"elementwise"`` | ``"joint"``), ``window`` (``"none"`` or a scipy window),
``taps`` (``p``; the delay follows eq. 9), ``tap_energy`` (float >= 0) override
``[filter]``; ``estimate`` (an :class:`~synth.measured.identify.Estimate` to reuse, e.g.
``design.artifacts["estimate"]``) skips the identification.

The design (steps 2-4) reads the estimate only, never the stand-in's polynomials; the
certificate and the evaluation (step 5) read the stand-in through the plant interface
of :mod:`synth.plant` (its frequency response; its ``model`` for the time simulation).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

from types import MappingProxyType

from ...measured.identify import Estimate, IllConditionedWarning
from ..contract import Task
from . import setup as _setup
from .setup import Setup
from .spec import FIRSpec

__all__ = ["FIRInverse", "Estimate", "FIRSpec", "IllConditionedWarning", "Setup"]


class FIRInverse(Task):
    """Task ``fir_inverse``: the model-less MIMO FIR inverse feedforward ``u = F r``.

    Identify the stage (an ETFE of simulated or measured experiments, or a measured FRF),
    invert it frequency by frequency, fit a matrix of FIR filters to the inverse (or to the
    product ``G F``) and window it, so that ``G F ~ I z^-q``; certify the product on the
    true plant (and on the measured points).  The pipeline is in the module docstring.

    Methods
    -------
    ``"cvxpy"``
        The least squares through :func:`synth.solve.solve` (Clarabel by default).
    ``"closed_form"``
        Householder QR (element-wise) or Cholesky with one refinement step (joint).

    Options
    -------
    ``fit``, ``window``, ``taps``, ``tap_energy``, ``estimate``: see :data:`OPTIONS` of
    :mod:`.setup`.

    References
    ----------
    .. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
       feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
    """

    NAME = "fir_inverse"
    METHODS = ("cvxpy", "closed_form")
    OPTIONS = MappingProxyType(_setup.OPTIONS)

