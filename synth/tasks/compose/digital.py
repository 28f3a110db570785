"""Where a continuous stage becomes the discrete plant the DSP sees (the one place).

A compose problem may give Eielsen et al. [3]_'s continuous stage (``[plant] kind =
"continuous"``, ``G(s) = b0 / (s^2 + a1 s + a0)``, eq. 3) with its digital implementation in a
``[digital]`` table::

    [digital]
    fs_hz = 100000.0          # the DSP's sampling rate (Eielsen et al. Sec. 5.2: 100 kHz)
    filter_order = 2          # W_r = W_a, unity-gain Butterworth (eq. 17); 0: none
    filter_cutoff_hz = 745.0  # their cutoff (the continuous_rc task's tuned omega_c)

As in the ``continuous_rc`` task's digital implementation (Fig. 5a), the analog chain
between the DAC and the ADC -- reconstruction filter ``W_r``, plant ``G``, anti-aliasing
filter ``W_a`` -- is sampled exactly by a zero-order hold as one plant ``G-bar = W_r G W_a``
(:meth:`synth.lti.ContinuousTF.discretize` with ``"zoh"``); the DSP measures ``W_a y`` and
runs the PI law ``C(z) = k_p + k_i T_s/(z - 1)`` and the RC at ``fs_hz``.  From then on the
stage is a discrete plant like those of Li et al. [1]_ and C.-X. Li et al. (2015) [2]_, and
every scheme is built, certified and simulated on it alike.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
.. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...filters.analog import analog_chain
from ...lti import ContinuousTF, DiscreteTF
from ...plant import require_model

__all__ = ["DigitalSpec", "dsp_plant"]


@dataclass(frozen=True)
class DigitalSpec:
    """The ``[digital]`` table: sampling rate and the analog filters ``W_r = W_a``."""

    fs_hz: float
    filter_order: int = 0
    filter_cutoff_hz: float | None = None

    def analog_chain(self, plant: ContinuousTF) -> ContinuousTF:
        """``G-bar = W_r G W_a`` (``G`` itself without filters), by the continuous_rc
        task's :func:`~synth.filters.analog.analog_chain`.

        Parameters
        ----------
        plant : ContinuousTF
            ``G(s)``.
        """
        if not self.filter_order:
            return plant
        return analog_chain(plant, self.filter_order, 2 * np.pi * self.filter_cutoff_hz)


def dsp_plant(plant, digital: DigitalSpec | None) -> DiscreteTF:
    """The discrete plant the DSP sees: ``plant`` itself when discrete, else the ZOH
    sampling of ``W_r G W_a`` at ``digital.fs_hz`` (see the module docstring).

    Parameters
    ----------
    plant : synth.plant.Plant
        The stage as written (discrete, or continuous).
    digital : DigitalSpec or None
        The ``[digital]`` table (a continuous plant only).

    References
    ----------
    .. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
       repetitive control: application in nanopositioning".

    Examples
    --------
    Eielsen et al. [3]_ eq. (3) (Table 1) at 100 kHz, no filters: the DC gain is kept by the ZOH.

    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
    >>> p = dsp_plant(g, DigitalSpec(100e3))
    >>> p.fs_hz, round(float(abs(p.frequency_response([0.0])[0])), 5)
    (100000.0, 0.11071)
    """
    if plant.fs_hz is not None:
        return plant
    model = require_model(plant, needed_for="the ZOH sampling of a continuous stage for its "
                                            "digital implementation")
    return digital.analog_chain(model).discretize(digital.fs_hz, "zoh")
