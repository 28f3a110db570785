"""Time-varying gains of the plug-in loops: MRC's ``beta`` ramp.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import numpy as np

from .signals import schedule

__all__ = ["beta_schedule"]


def beta_schedule(n: int, period: int, beta: float, cycles) -> np.ndarray:
    """Per-sample ``beta(k)``: 0 until ``cycles[0]`` periods, linear to ``beta`` at ``cycles[1]``.

    Li et al. [1]_ Sec. III-C (Fig. 6): 0 for the first 2.5 cycles, linear to 0.9 over
    cycles 2.5-4.5, then 0.9 (:func:`synth.harness.signals.schedule`).

    Parameters
    ----------
    n : int
        Number of samples.
    period : int
        Samples per cycle (``N``).
    beta : float
        The final ``beta``.
    cycles : tuple of float
        ``(start, end)`` of the ramp, in cycles.

    Returns
    -------
    numpy.ndarray
        ``beta(k)`` for ``k = 0 .. n - 1``.

    Examples
    --------
    >>> b = beta_schedule(600, 100, 0.9, (2.5, 4.5))
    >>> float(b[249]), round(float(b[350]), 12), float(b[599])
    (0.0, 0.45, 0.9)
    """
    start, end = cycles
    return schedule(n, [start * period, end * period], [0.0, beta])
