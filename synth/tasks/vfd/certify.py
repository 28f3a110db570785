"""Certificate of a ``vfd`` design: the small-gain condition (21) of every scheme on the
verification grid (8x denser in omega, 4x in d than the design grid), eq. (23), and the
bounds a constrained design promised.

Everything that depends on the design -- ``G``, ``n1`` and the bounds ``max_gain_bound`` and
``small_gain_margin`` the design was asked to meet -- is read from the stored ``values``, so
``synth check`` (:func:`synth.tasks.contract.recertify`, a setup without options) repeats the
same checks.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...harness.certify import check_from_values, merge_members
from ...lti import fir_response
from ...result import Certificate, Check
from .schemes import LoopSetup, lagrange_taps
from .wls import verification_grids, vfd_response

__all__ = ["certificate", "fdfrc_small_gain", "GAIN_TOL"]

#: Slack on a bound the design imposed (the active-set refinement stops at 1e-7).
GAIN_TOL = 1e-6

_EQ21 = "|F z^-N (1 - kc z^m C_i T)| < 1 for all omega and d (seed 000 eq. 21)"


def fdfrc_small_gain(st: LoopSetup, G, n1: int):
    """``|F(e^{j omega}, d)| |1 - kc z^m C_i T|`` and ``|F|`` on the verification grid.

    :meth:`LoopSetup.small_gain` (eq. 21, the closed-form special case of
    :func:`synth.harness.small_gain`) over every ``d`` at once.
    """
    omv, dv = verification_grids(st.spec.filter)
    fabs = np.abs(vfd_response(G, n1, omv, dv))
    return omv, dv, fabs * st.loop_factor(omv)[:, None], fabs


def _fixed_filter_checks(st: LoopSetup, omv) -> list[Check]:
    """Eq. (21) for LIFRC (every ``d`` in ``[1, 2]``) and RC: they do not depend on ``G``."""
    spec = st.spec
    q = spec.q_taps
    nq = -(q.size - 1) // 2
    lf = st.loop_factor(omv)
    f_hz = st.hz(omv)
    d_lag = 1.0 + verification_grids(spec.filter)[1]
    taps = np.stack([np.convolve(lagrange_taps(d, spec.lagrange_order), q) for d in d_lag])
    lag = np.abs(fir_response(taps, omv, first_index=nq))
    return [check_from_values("small_gain_LIFRC", lag * lf[:, None], bound=1.0,
                              frequency_hz=f_hz, description="LIFRC, d in [1, 2]: " + _EQ21,
                              other_axes={"d": d_lag}),
            check_from_values("small_gain_RC", np.abs(fir_response(q, omv, first_index=nq)) * lf,
                              bound=1.0, frequency_hz=f_hz, description="RC: " + _EQ21)]


def _measured(name: str, values, ml, st: LoopSetup, *, bound: float, description: str,
              other_axes=None) -> Check:
    """``<name>_measured``: a check on the measured frequencies, the loop closed on the data
    (worst over each uncertainty disc), with the measured band and largest gap in ``where``."""
    c = check_from_values(name + "_measured", values, bound=bound, frequency_hz=st.hz(ml.omega),
                          description=f"{description}; {ml.note()}", other_axes=other_axes)
    return dataclasses.replace(c, where={**c.where, **ml.where()})


def _measured_checks(st: LoopSetup, G, n1, values: dict, ml) -> list[Check]:
    """The ``_measured`` twins of every eq. (21) check (they involve the plant through ``T``):
    ``|F|`` times the loop factor closed on the data ``ml``, worst over each disc."""
    spec = st.spec
    w = ml.omega
    q = spec.q_taps
    nq = -(q.size - 1) // 2
    d_lag = 1.0 + verification_grids(spec.filter)[1]
    taps = np.stack([np.convolve(lagrange_taps(d, spec.lagrange_order), q) for d in d_lag])
    checks = []
    if G is not None:
        dv = verification_grids(spec.filter)[1]
        sg = st.measured_small_gain(vfd_response(G, n1, w, dv), ml).worst
        checks.append(_measured("small_gain_FDFRC", sg, ml, st, bound=1.0,
                                description="FDFRC: " + _EQ21, other_axes={"d": dv}))
    checks.append(_measured(
        "small_gain_LIFRC",
        st.measured_small_gain(fir_response(taps, w, first_index=nq), ml).worst, ml, st,
        bound=1.0,
        description="LIFRC, d in [1, 2]: " + _EQ21, other_axes={"d": d_lag}))
    checks.append(_measured("small_gain_RC",
                            st.measured_small_gain(fir_response(q, w, first_index=nq),
                                                   ml).worst,
                            ml, st, bound=1.0, description="RC: " + _EQ21))
    if G is not None and values.get("small_gain_margin") is not None:
        eps = float(values["small_gain_margin"])
        checks.append(_measured(
            "small_gain_margin", sg, ml, st, bound=1.0 - eps + GAIN_TOL, other_axes={"d": dv},
            description=f"FDFRC eq. (21) with margin: <= 1 - {eps:g} (+{GAIN_TOL:g})"))
    return checks


def certificate(st: LoopSetup, values: dict) -> Certificate:
    """Checks of eq. (21) for FDFRC (all d), LIFRC (all d in [1, 2]) and RC, and eq. (23).

    Parameters
    ----------
    st : LoopSetup
    values : dict
        The design's values (arrays or, from JSON, lists): ``G`` (None when the design
        failed: the checks that do not need it remain), ``n1``, ``max_gain_bound`` and
        ``small_gain_margin`` (None when not imposed).

    Returns
    -------
    Certificate
        ``baseline_stability``, ``small_gain_FDFRC`` (with ``G``), ``small_gain_LIFRC``,
        ``small_gain_RC``, ``kc_range``, then ``max_gain`` and ``small_gain_margin`` when the
        design imposed them (with ``G``); when the plant has a measurement, the ``_measured``
        twins of the small-gain checks (FDFRC, LIFRC, RC, margin) on the measured frequencies,
        the loop closed on the data and worst over each uncertainty disc (model checks stay);
        for a family of measurements each is the worst member's, the member named
        (:func:`synth.harness.certify.merge_members`).
    """
    omv, dv = verification_grids(st.spec.filter)
    f_hz = st.hz(omv)
    g = values.get("G")
    checks = [st.baseline_check]
    if g is not None:
        _, _, sg, fabs = fdfrc_small_gain(st, np.asarray(g, dtype=float), int(values["n1"]))
        checks.append(check_from_values("small_gain_FDFRC", sg, bound=1.0, frequency_hz=f_hz,
                                        description="FDFRC: " + _EQ21, other_axes={"d": dv}))
    checks += _fixed_filter_checks(st, omv)
    checks.append(Check("kc_range", abs(st.kc - 1.0), 1.0, None, 1,
                        "0 < kc < 2, i.e. |kc - 1| < 1 (seed 000 eq. 23)"))
    G = None if g is None else np.asarray(g, dtype=float)
    n1 = None if g is None else int(values["n1"])
    measured = [] if not st.members else merge_members(
        [_measured_checks(st, G, n1, values, ml) for ml in st.members],
        [ml.source for ml in st.members])
    if g is None:
        return Certificate(tuple(checks + measured))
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
    return Certificate(tuple(checks + measured))
