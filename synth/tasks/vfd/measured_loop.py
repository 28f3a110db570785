"""The loop factor of Li et al. [1]_ eq. (21) closed on a measured plant response.

:class:`MeasuredLoop` holds ``|1 - kc z^m C_i T(G)|`` at the measured frequencies, nominal
and worst over each uncertainty disc; :meth:`.setup.Setup.measured_small_gain` multiplies
it by ``|F|`` (:func:`per_frequency`).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MeasuredLoop", "per_frequency"]


def per_frequency(fa: np.ndarray, factor: np.ndarray) -> np.ndarray:
    """``fa * factor`` with ``factor`` (one value per frequency) along ``fa``'s first axis.

    Parameters
    ----------
    fa : ndarray, shape (n, ...)
        Values per frequency (first axis), e.g. ``|F|`` per ``d``.
    factor : ndarray, shape (n,)

    Examples
    --------
    >>> per_frequency(np.ones((2, 3)), np.array([2.0, 3.0]))[:, 0].tolist()
    [2.0, 3.0]
    """
    return fa * factor.reshape((-1,) + (1,) * (fa.ndim - 1))


@dataclass(frozen=True)
class MeasuredLoop:
    """The part of eq. (21) that does not depend on ``F``, with ``T`` closed on measured data.

    ``|1 - kc z^m C_i T(G)|``, ``T(G) = G C_f/(1 + G C_f)``, at the measured frequencies
    (0 Hz dropped: the PI integrator has its pole there), for the measured response
    ``G-hat`` (``nominal``) and for the worst plant of each uncertainty disc (``worst``,
    exact: ``T`` is a Moebius map of ``G``,
    :func:`synth.certify.measured_checks.small_gain_on_data`).
    Every eq. (21) on data is ``|F| * worst``: ``F`` does not depend on the plant.

    Attributes
    ----------
    omega : ndarray
        Measured frequencies used (rad/sample).
    nominal, worst : ndarray
        The loop factor on ``omega``.
    band_hz : tuple of float
        The measured band (all points, 0 Hz included).
    largest_gap_hz : float
        Widest spacing of the measured frequencies.
    discs : bool
        Whether the measurement has uncertainty radii.
    source : str
    """

    omega: np.ndarray
    nominal: np.ndarray
    worst: np.ndarray
    band_hz: tuple
    largest_gap_hz: float
    discs: bool
    source: str

    def note(self) -> str:
        """What a check on these points claims (for the check's description)."""
        lo, hi = self.band_hz
        disc = ("worst case over each point's uncertainty disc" if self.discs
                else "no uncertainty radii given: the measured values taken as exact")
        return (f"loop closed on the measured response {self.source} at its "
                f"{self.omega.size} measured frequencies in {lo:g}..{hi:g} Hz (0 Hz dropped: "
                f"the PI integrator's pole), {disc}; largest gap {self.largest_gap_hz:g} Hz, "
                "nothing claimed between the measured points or outside the band")

    def where(self) -> dict:
        """The measured band and the largest gap, for a check's ``where``."""
        return {"measured_band_lo_hz": self.band_hz[0], "measured_band_hi_hz": self.band_hz[1],
                "measured_largest_gap_hz": self.largest_gap_hz}
