"""The analog chain of a continuous stage: ``W_r G W_a``.

Between the DAC and the ADC a continuous stage ``G(s)`` sits behind a reconstruction
filter ``W_r`` and before an anti-aliasing filter ``W_a``; with ``W_a = W_r`` (a
unity-gain second-order Butterworth, Eielsen et al. [1]_ eq. 17, or a first-order
low-pass, eq. 18) the DSP sees ``G-bar = W_r G W_a`` (eq. 6), sampled by ZOH in a digital
implementation (Sec. 5.2, Fig. 5a).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from functools import lru_cache

from ..lti import ContinuousTF, butterworth
from ..plant import require_model

__all__ = ["analog_chain", "filter_tf"]


def filter_tf(order: int, cutoff_rad_s: float) -> ContinuousTF:
    """``W_a = W_r``: unity-gain Butterworth of order 2 (eq. 17) or first-order low-pass (eq. 18).

    Built once per ``(order, cutoff)`` and process (the J_C tuning of the
    ``continuous_rc`` task asks for every grid cutoff once per ``k_i``); the coefficient
    arrays are read-only.

    Parameters
    ----------
    order : int
        1 or 2.
    cutoff_rad_s : float
        The cutoff ``omega_c``.

    Returns
    -------
    synth.lti.ContinuousTF

    Examples
    --------
    >>> filter_tf(1, 100.0).den.tolist()
    [1.0, 100.0]
    """
    return _filter_tf(int(order), float(cutoff_rad_s))


@lru_cache(maxsize=1024)
def _filter_tf(order: int, cutoff_rad_s: float) -> ContinuousTF:
    tf = butterworth(order, cutoff_rad_s)
    tf.num.flags.writeable = False
    tf.den.flags.writeable = False
    return tf


def analog_chain(plant, filter_order: int, omega_c_rad_s: float) -> ContinuousTF:
    """``G-bar = W_r G W_a`` (eq. 6): the plant between its reconstruction and
    anti-aliasing filters (``W_a = W_r``, :func:`filter_tf`), as polynomials.

    Parameters
    ----------
    plant : synth.plant.Plant
        The continuous stage ``G(s)``; its model is required (polynomials).
    filter_order : int
        2 (eq. 17) or 1 (eq. 18).
    omega_c_rad_s : float
        Cutoff of both filters.

    Returns
    -------
    synth.lti.ContinuousTF
        ``G-bar``, of relative degree that of ``G`` plus ``2 filter_order``.

    Examples
    --------
    >>> import numpy as np
    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])     # Eielsen et al. Table 1
    >>> gb = analog_chain(g, 1, 2 * np.pi * 495.0)
    >>> gb.relative_degree, round(gb.dcgain() / g.dcgain(), 12)
    (4, 1.0)
    """
    model = require_model(plant, needed_for="the sampled analog chain W_r G W_a of the digital "
                                            "implementation (seed 003 Sec. 5.2)")
    w = filter_tf(filter_order, omega_c_rad_s)
    return w * model * w
