"""Problem-file sections of the ``vfd`` task (Li et al. [1]_) and their typed form.

The ``[filter]`` table is the Farrow filter's (:func:`synth.filters.farrow.parse_filter`).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...filters.farrow import VFDFilterSpec, parse_filter
from ...lti import DiscreteTF
from ...problem.controller import Controller, open_loop_plant, parse_controller
from ...problem.reader import Reader
from ...problem.sections import parse_plant

__all__ = ["VFDSpec", "parse_spec"]


@dataclass(frozen=True)
class VFDSpec:
    """Typed content of a ``vfd`` problem file.

    Attributes
    ----------
    plant : DiscreteTF
        Li et al. [1]_ eq. (26) at ``fs_hz``.
    kp, ki : float or None
        PI ``C_f(z) = kp + ki Ts/(z - 1)`` (Table I: 0.1, 6000); None for another controller.
    kc : float
        RC gain (Table I: 1; stability needs ``0 < kc < 2``, eq. 23).
    q_taps : ndarray
        Zero-phase low-pass ``q(z)`` of RC and LIFRC, taps for ``n = -(len-1)/2 ..``
        (Sec. II-D: 0.25, 0.5, 0.25).
    lagrange_order : int
        ``M`` of the Lagrange fractional delay of LIFRC (eq. 24-25; 3).
    filter : synth.filters.farrow.VFDFilterSpec
    evaluation : dict or None
        ``scan_hz``, ``range_um``, ``periods``, ``steady_periods``, ``simulate``.
    controller : synth.problem.controller.Controller or None
        The baseline controller ``C_f`` (None: the PI of ``kp``, ``ki``).
    """

    plant: DiscreteTF
    kp: float | None
    ki: float | None
    kc: float
    q_taps: np.ndarray
    lagrange_order: int
    filter: VFDFilterSpec
    evaluation: dict | None
    controller: Controller | None = None

    @property
    def fs_hz(self) -> float:
        return self.plant.fs_hz


def parse_spec(r: Reader) -> VFDSpec:
    """Read the ``vfd`` sections: ``[plant]``, ``[controller]``, ``[rc]``, ``[filter]``,
    ``[evaluation]`` (optional).

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The problem table.
    """
    plant = parse_plant(r.section("plant"))
    controller = parse_controller(r.section("controller"), plant.fs_hz)
    kp, ki = controller.kp, controller.ki
    plant = open_loop_plant(plant, controller)  # a measured closed loop T -> P
    rc = r.section("rc")
    kc = rc.float("kc")
    q = rc.floats("lowpass", [0.25, 0.5, 0.25])
    if q.size % 2 == 0:
        raise rc.error("lowpass", f"expected an odd number of zero-phase taps, got {q.size}")
    m_lag = rc.int("lagrange_order", 3, min=1, max=64)  # M + 1 taps, O(M^2) to build
    rc.finish()
    filt = parse_filter(r.section("filter"))
    ev = r.optional_section("evaluation")
    evaluation = None
    if ev is not None:
        evaluation = {
            "scan_hz": ev.floats("scan_hz", positive=True).tolist(),
            "range_um": ev.float("range_um", positive=True),
            "periods": ev.int("periods", min=2),
            "steady_periods": ev.int("steady_periods", min=1),
            "simulate": ev.bool("simulate", True),
        }
        if evaluation["steady_periods"] >= evaluation["periods"]:
            raise ev.error("steady_periods", f"expected fewer than periods = "
                                             f"{evaluation['periods']}, got "
                                             f"{evaluation['steady_periods']}")
        nyq = plant.fs_hz / 2
        bad = [f for f in evaluation["scan_hz"] if f >= nyq]
        if bad:
            raise ev.error("scan_hz", f"expected frequencies below Nyquist {nyq:g} Hz, got {bad}")
        ev.finish()
    return VFDSpec(plant, kp, ki, kc, q, m_lag, filt, evaluation, controller)
