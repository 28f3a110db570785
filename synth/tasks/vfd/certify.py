"""Certificate of a ``vfd`` design: the small-gain condition (21) of every scheme on the
verification grid (8x denser in omega, 4x in d than the design grid), eq. (23), and the
bounds a constrained design promised."""

from __future__ import annotations

import numpy as np

from ...harness.certify import check_from_values
from ...result import Certificate, Check
from .schemes import LoopSetup, fir_response, lagrange_taps
from .wls import verification_grids, vfd_response

__all__ = ["certificate", "fdfrc_small_gain", "GAIN_TOL"]

#: Slack on a bound the design imposed (the active-set refinement stops at 1e-7).
GAIN_TOL = 1e-6


def fdfrc_small_gain(st: LoopSetup, G, n1: int):
    """``|F(e^{j omega}, d)| |1 - kc z^m C_i T|`` and ``|F|`` on the verification grid."""
    omv, dv = verification_grids(st.spec.filter)
    fabs = np.abs(vfd_response(G, n1, omv, dv))
    return omv, dv, fabs * st.loop_factor(omv)[:, None], fabs


def certificate(st: LoopSetup, values: dict) -> Certificate:
    """Checks of eq. (21) for FDFRC (all d), LIFRC (all d in [1, 2]) and RC, and eq. (23)."""
    spec = st.spec
    if values.get("G") is None:
        return Certificate(())
    G = np.asarray(values["G"], dtype=float)
    omv, dv, sg, fabs = fdfrc_small_gain(st, G, int(values["n1"]))
    f_hz = st.hz(omv)
    desc = "|F z^-N (1 - kc z^m C_i T)| < 1 for all omega and d (seed 000 eq. 21)"
    checks = [
        Check("baseline_stability", st.rho, 1.0, None, 1,
              "largest pole modulus of the PI loop < 1 (seed 000 Theorem 1)"),
        check_from_values("small_gain_FDFRC", sg, bound=1.0, frequency_hz=f_hz,
                          description="FDFRC: " + desc, other_axes={"d": dv}),
    ]
    q = spec.q_taps
    nq = -(q.size - 1) // 2
    lf = st.loop_factor(omv)
    d_lag = 1.0 + dv
    taps = np.stack([np.convolve(lagrange_taps(d, spec.lagrange_order), q) for d in d_lag],
                    axis=1)
    lag = np.abs(np.exp(-1j * np.outer(omv, np.arange(nq, nq + taps.shape[0]))) @ taps)
    checks.append(check_from_values("small_gain_LIFRC", lag * lf[:, None], bound=1.0,
                                    frequency_hz=f_hz, description="LIFRC, d in [1, 2]: " + desc,
                                    other_axes={"d": d_lag}))
    checks.append(check_from_values("small_gain_RC", np.abs(fir_response(q, nq, omv)) * lf,
                                    bound=1.0, frequency_hz=f_hz, description="RC: " + desc))
    checks.append(Check("kc_range", abs(st.kc - 1.0), 1.0, None, 1,
                        "0 < kc < 2, i.e. |kc - 1| < 1 (seed 000 eq. 23)"))
    if values.get("max_gain_bound") is not None:
        checks.append(check_from_values(
            "max_gain", fabs, bound=float(values["max_gain_bound"]) + GAIN_TOL,
            frequency_hz=f_hz, other_axes={"d": dv},
            description=f"|F(e^jw, d)| <= {values['max_gain_bound']:g} (+{GAIN_TOL:g}) "
                        "(Theorem 1 assumes |F| <= 1)"))
    if values.get("small_gain_margin") is not None:
        eps = float(values["small_gain_margin"])
        checks.append(check_from_values(
            "small_gain_margin", sg, bound=1.0 - eps + GAIN_TOL, frequency_hz=f_hz,
            other_axes={"d": dv},
            description=f"FDFRC eq. (21) with margin: <= 1 - {eps:g} (+{GAIN_TOL:g})"))
    return Certificate(tuple(checks))
