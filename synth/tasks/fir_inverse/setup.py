"""The setup of task ``fir_inverse``: the options applied, the identification run.

:func:`setup` applies the options (:data:`OPTIONS`) to ``[filter]`` and runs the
identification (or reuses an ``estimate``): the design sees the
:class:`~synth.measured.identify.Estimate` only, never the stand-in's polynomials
(Omidbeike et al. [1]_ is model-less).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...filters.fir_inverse import eq9_delay, parse_window
from ...measured.identify import Estimate
from .experiment import identify
from .spec import FITS, FIRSpec

__all__ = ["OPTIONS", "Setup", "setup"]

#: The keyword options of ``synthesize(...)`` for this task (they override ``[filter]``).
OPTIONS = {
    "fit": "'elementwise' (seed 004 eq. 11, per element of G^-1) or 'joint' (the product "
           "G F, beyond the seed); overrides filter.fit",
    "window": "'none' or a scipy.signal.get_window window, centred on the delay (eq. 12-16); "
              "overrides filter.window",
    "taps": "p, the number of taps (1 <= p <= frequency_samples); the delay follows eq. (9)",
    "tap_energy": "weight >= 0 of the tap-energy regulariser lambda ||a||^2; overrides "
                  "filter.tap_energy",
    "estimate": "an Estimate to reuse (e.g. design.artifacts['estimate']): skips the "
                "identification",
}


@dataclass(frozen=True)
class Setup:
    """What the design of a ``fir_inverse`` problem starts from.

    Attributes
    ----------
    spec : FIRSpec
        The problem with the options applied to ``[filter]``.
    estimate : Estimate
        The ETFE of the identification (what the design reads; the certificate and the
        evaluation read ``spec.plant``, the true stand-in).
    """

    spec: FIRSpec
    estimate: Estimate


def _apply_options(spec: FIRSpec, options: dict) -> FIRSpec:
    """``spec`` with the ``[filter]`` entries of ``options`` (:data:`OPTIONS`) overridden."""
    f = spec.filter
    changes = {}
    if "fit" in options:
        if options["fit"] not in FITS:
            raise ValueError(f"fit: expected one of {', '.join(FITS)}, got {options['fit']!r}")
        changes["fit"] = options["fit"]
    if "window" in options:
        changes["window"] = parse_window(options["window"])
    if "taps" in options:
        p = options["taps"]
        m_grid = spec.identification.frequency_samples
        if isinstance(p, bool) or not isinstance(p, int | np.integer) or not 1 <= p <= m_grid:
            raise ProblemError(f"taps: expected an integer in [1, frequency_samples = {m_grid}] "
                               f"(eq. 11 needs at least as many frequency samples as "
                               f"unknowns), got {p!r}")
        changes["taps"] = int(p)
        changes["delay"] = eq9_delay(int(p))
    if "tap_energy" in options:
        lam = float(options["tap_energy"])
        if not (np.isfinite(lam) and lam >= 0):
            raise ValueError(f"tap_energy: expected a finite non-negative number, got {lam}")
        changes["tap_energy"] = lam
    if changes:
        spec = dataclasses.replace(spec, filter=dataclasses.replace(f, **changes))
    return spec


def setup(spec: FIRSpec, **options) -> Setup:
    """Apply the options (:data:`OPTIONS`) and run (or reuse) the identification.

    Parameters
    ----------
    spec : FIRSpec
    **options
        Each one of :data:`OPTIONS`.

    Raises
    ------
    TypeError
        ``estimate`` is not an :class:`~synth.measured.identify.Estimate`.
    ValueError
        A bad ``fit`` or ``tap_energy``, an unknown ``window``.
    synth.ProblemError
        ``taps`` above the frequency samples, an estimate on another grid, or bad
        measured records.
    """
    spec = _apply_options(spec, options)
    est = options.get("estimate")
    if est is None:
        return Setup(spec, identify(spec))
    if not isinstance(est, Estimate):
        raise TypeError(f"estimate: expected an Estimate, got {type(est).__name__}")
    if est.G.shape[0] != spec.identification.frequency_samples:
        raise ProblemError(f"estimate: expected {spec.identification.frequency_samples} "
                           f"frequency samples, got {est.G.shape[0]}")
    return Setup(spec, est)
