"""Unity-feedback loops of discrete systems and the stable-baseline check."""

from __future__ import annotations

import numpy as np

from .. import factored
from ..errors import ProblemError
from .discrete import DiscreteTF, check_same_rate
from .polynomials import product_factors


def feedback(plant: DiscreteTF, controller: DiscreteTF) -> DiscreteTF:
    """Closed loop ``T = P C / (1 + P C)`` of a unity-feedback loop.

    Parameters
    ----------
    plant, controller : DiscreteTF
        ``P`` and ``C``, at the same sampling rate.

    Examples
    --------
    >>> p = DiscreteTF([0.5], [1.0, 0.0], 1.0)
    >>> feedback(p, DiscreteTF([1.0], [1.0], 1.0)).den
    array([1. , 0.5])
    """
    check_same_rate(plant, controller)
    if plant.factors is not None or controller.factors is not None:
        # the closed loop's poles from its state space (the cascades of P and C), never as
        # the roots of den_P den_C + num_P num_C: at high rates those lose their digits
        zp, zc = plant.zpk(), controller.zpk()
        poles = factored.closed_loop_poles(zp, zc)
        zeros, _, gain = product_factors(zp, zc)
        rel = plant.relative_degree + controller.relative_degree
        if rel == 0:  # feedthrough: the leading coefficient is k/(1 + k)
            gain = gain / (1.0 + gain)
        return DiscreteTF.from_zpk(zeros, poles, gain, plant.fs_hz)
    num = np.polymul(plant.num, controller.num)
    den = np.polyadd(np.polymul(plant.den, controller.den), num)
    return DiscreteTF(num, den, plant.fs_hz)


def require_stable_loop(plant: DiscreteTF, controller: DiscreteTF, *, what: str = "baseline loop",
                        key: str | None = None):
    """Raise :class:`ProblemError` (naming ``key``) unless the unity-feedback loop is stable.

    Theorem 1 of Li et al. [1]_ and of C.-X. Li et al. (2015) [2]_ assumes a stable baseline
    loop before any RC is plugged in; this is checked before every design.

    Parameters
    ----------
    plant, controller : DiscreteTF
        ``P`` and ``C`` of the unity-feedback loop.
    what : str, default "baseline loop"
        The loop's name in the message.
    key : str, optional
        The problem-file key the error names.

    Returns
    -------
    float
        The largest closed-loop pole modulus (< 1).

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.
    """
    t = feedback(plant, controller)
    poles = t.poles()
    rho = float(np.max(np.abs(poles)))
    if not rho < 1.0:
        p = complex(poles[np.argmax(np.abs(poles))])
        at = f"{p.real:.6g}" if p.imag == 0 else f"{p.real:.6g} {p.imag:+.6g}j"
        raise ProblemError(
            f"the {what} is unstable: largest closed-loop pole modulus {rho:.6g} >= 1 "
            f"(pole at z = {at}); RC can only be plugged into a stable loop (seed 000/001 "
            "Theorem 1)", key=key
        )
    return rho

