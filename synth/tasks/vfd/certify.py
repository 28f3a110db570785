"""Certificate of a ``vfd`` design: the small-gain condition (21) of every scheme over the
continuum of frequencies and delays, eq. (23), and the bounds a constrained design promised.

The small-gain checks of the model (``small_gain_FDFRC``, ``small_gain_LIFRC``,
``small_gain_RC``) start from the verification grid (8x denser in omega,
4x in d than the design grid; its maximum is the check's ``grid_value``), refines the worst
grid points by a local search in omega and d, and bounds how far the function can rise
between neighbouring grid points from its coefficients
(:func:`synth.certify.continuum_fd.fd_continuum_check`,
:func:`~synth.certify.continuum.continuum_check`):
``F(z, d)`` and the Lagrange filter are polynomials in ``z^-1`` and ``d``, and the loop factor
``|1 - kc z^m C_i T| = |z^n_u - kc B_u(z) B_f(z)/beta^2|`` (:func:`loop_factor_polynomial`)
is the modulus of a polynomial on the unit circle.  A check passes only when that bound over
the whole band and every ``d`` is below its limit (``proven``).  The ``_measured`` twins stay
sampled: nothing is claimed between measured frequencies.  So do ``max_gain`` and
``small_gain_margin``: they check the bound a constrained design imposed on the verification
grid (active there, so a between-points bound cannot prove it; the refined value may exceed it
by ~1e-6 between grid points), while the stability check ``small_gain_FDFRC`` is proven.

Everything that depends on the design -- ``G``, ``n1`` and the bounds ``max_gain_bound`` and
``small_gain_margin`` the design was asked to meet -- is read from the stored ``values``, so
``synth check`` (:func:`synth.tasks.runner.recertify`, a setup without options) repeats the
same checks.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...certify.continuum import continuum_check
from ...certify.continuum_fd import fd_continuum_check
from ...certify.grid import check_from_values, merge_members
from ...certify.measured_checks import Worst, check_from_worst
from ...filters.farrow import verification_grids, vfd_response
from ...filters.lagrange import lagrange_g, lagrange_taps
from ...lti import fir_response
from ...result import Certificate, Check
from .setup import Setup

__all__ = ["certificate", "fdfrc_small_gain", "GAIN_TOL", "loop_factor_polynomial"]

#: Slack on a bound the design imposed (the active-set refinement stops at 1e-7).
GAIN_TOL = 1e-6

_EQ21 = "|F z^-N (1 - kc z^m C_i T)| < 1 for all omega and d (seed 000 eq. 21)"


def fdfrc_small_gain(st: Setup, G, n1: int):
    """``|F(e^{j omega}, d)| |1 - kc z^m C_i T|`` and ``|F|`` on the verification grid.

    :meth:`Setup.small_gain` (eq. 21, the closed-form special case of
    :func:`synth.harness.small_gain`) over every ``d`` at once.

    Parameters
    ----------
    st : Setup
    G : array_like, shape (L, K + 1)
        The Farrow matrix of ``F(z, d)``.
    n1 : int
        Index of the first tap of ``F``.

    Returns
    -------
    omega, d : ndarray
        The verification grids (``omega`` in rad/sample).
    small_gain, fabs : ndarray, shape (len(omega), len(d))
    """
    omv, dv = verification_grids(st.spec.filter)
    fabs = np.abs(vfd_response(G, n1, omv, dv))
    return omv, dv, fabs * st.loop_factor(omv)[:, None], fabs


def loop_factor_polynomial(st: Setup) -> np.ndarray:
    """``p`` (descending powers of ``z``) with ``|p(e^{j omega})| = |1 - kc z^m C_i T|``.

    On the unit circle ``z^m C_i T = B_u(z) B_u(1/z)/beta^2 = z^-n_u B_u(z) B_f(z)/beta^2``
    (eq. 22, :meth:`synth.filters.zpetc.ZPETC.product_response`; ``B_f`` the flipped ``B_u``), so
    ``1 - kc z^m C_i T = z^-n_u (z^n_u - kc B_u B_f/beta^2)``.

    Parameters
    ----------
    st : Setup
        Its ``inverse`` (``C_i``) and ``kc``.

    Examples
    --------
    >>> from pathlib import Path
    >>> import synth
    >>> from synth import load_problem
    >>> root = Path(synth.__file__).resolve().parents[1]
    >>> st = Setup(load_problem(root / "problems" / "fractional_rc.toml").spec)
    >>> w = np.linspace(0, np.pi, 5)
    >>> bool(np.allclose(np.abs(np.polyval(loop_factor_polynomial(st), np.exp(1j * w))),
    ...                  st.loop_factor(w)))
    True
    """
    inv = st.inverse
    b_u = np.asarray(inv.b_u, dtype=float)
    p = -st.kc * np.polymul(b_u, b_u[::-1]) / inv.scale
    p[inv.n_u] += 1.0
    return p


def _fixed_filter_checks(st: Setup, omv) -> list[Check]:
    """Eq. (21) for LIFRC (every ``d`` in ``[1, 2]``) and RC over the continuum: they do not
    depend on ``G``."""
    spec = st.spec
    q = spec.q_taps
    nq = -(q.size - 1) // 2
    lf = [(loop_factor_polynomial(st), [1.0])]
    d_lag = 1.0 + verification_grids(spec.filter)[1]
    lifrc = fd_continuum_check(
        "small_gain_LIFRC", lagrange_g(q, spec.lagrange_order), nq, bound=1.0, omega=omv,
        d=d_lag, fs_hz=st.fs_hz, factors=lf,
        description="LIFRC, d in [1, 2]: " + _EQ21 + "; over the whole band and every d")
    rc = continuum_check(
        "small_gain_RC", lambda om: np.abs(fir_response(q, om, first_index=nq))
        * st.loop_factor(om), bound=1.0, omega=omv, fs_hz=st.fs_hz,
        factors=[(q, [1.0])] + lf, description="RC: " + _EQ21 + "; over the whole band")
    return [lifrc, rc]


def _measured(name: str, values, ml, st: Setup, *, bound: float, description: str,
              other_axes=None) -> Check:
    """``<name>_measured``: a check on the measured frequencies, the loop closed on the data
    (worst over each uncertainty disc), with the measured band and largest gap in ``where``."""
    make = check_from_worst if isinstance(values, Worst) else check_from_values
    c = make(name + "_measured", values, bound=bound, frequency_hz=st.hz(ml.omega),
             description=f"{description}; {ml.note()}", other_axes=other_axes)
    return dataclasses.replace(c, where={**c.where, **ml.where()})


def _measured_checks(st: Setup, sg, values: dict, ml) -> list[Check]:
    """The ``_measured`` twins of every eq. (21) check (they involve the plant through ``T``):
    ``|F|`` times the loop factor closed on the data ``ml``, worst over each disc, each
    reduced to its worst a chunk of frequencies at a time (:meth:`Setup.measured_worst_over`).
    ``sg`` is FDFRC's (:meth:`Setup.fdfrc_measured_worst` of the design's ``G`` on ``ml``;
    None without a ``G``)."""
    spec = st.spec
    q = spec.q_taps
    nq = -(q.size - 1) // 2
    dv = verification_grids(spec.filter)[1]
    d_lag = 1.0 + dv
    taps = np.stack([np.convolve(a, q) for a in lagrange_taps(d_lag, spec.lagrange_order)])
    lifrc = st.measured_worst_over(lambda w: fir_response(taps, w, first_index=nq), ml,
                                   columns=taps.shape[0])
    rc = st.measured_worst_over(lambda w: fir_response(q, w, first_index=nq), ml,
                                columns=q.size)
    checks = []
    if sg is not None:
        checks.append(_measured("small_gain_FDFRC", sg, ml, st, bound=1.0,
                                description="FDFRC: " + _EQ21, other_axes={"d": dv}))
    checks.append(_measured("small_gain_LIFRC", lifrc, ml, st, bound=1.0,
                            description="LIFRC, d in [1, 2]: " + _EQ21, other_axes={"d": d_lag}))
    checks.append(_measured("small_gain_RC", rc, ml, st, bound=1.0,
                            description="RC: " + _EQ21))
    if sg is not None and values.get("small_gain_margin") is not None:
        eps = float(values["small_gain_margin"])
        checks.append(_measured(
            "small_gain_margin", sg, ml, st, bound=1.0 - eps + GAIN_TOL, other_axes={"d": dv},
            description=f"FDFRC eq. (21) with margin: <= 1 - {eps:g} (+{GAIN_TOL:g})"))
    return checks


def certificate(st: Setup, values: dict) -> Certificate:
    """Checks of eq. (21) for FDFRC (all d), LIFRC (all d in [1, 2]) and RC, and eq. (23).

    Parameters
    ----------
    st : Setup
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
        (:func:`synth.certify.grid.merge_members`).
    """
    omv, dv = verification_grids(st.spec.filter)
    g = values.get("G")
    checks = [st.baseline_check]
    lf = [(loop_factor_polynomial(st), [1.0])]
    if g is not None:
        g_arr, n1 = np.asarray(g, dtype=float), int(values["n1"])
        sg = fd_continuum_check("small_gain_FDFRC", g_arr, n1, bound=1.0, omega=omv, d=dv,
                                fs_hz=st.fs_hz, factors=lf,
                                description="FDFRC: " + _EQ21 + "; over the whole band and "
                                            "every d in [0, 1]")
        checks.append(sg)
    checks += _fixed_filter_checks(st, omv)
    checks.append(Check("kc_range", abs(st.kc - 1.0), 1.0, None, 1,
                        "0 < kc < 2, i.e. |kc - 1| < 1 (seed 000 eq. 23)"))
    fdfrc = ((None,) * len(st.members) if g is None
             else st.fdfrc_measured_worst(g_arr, n1))  # the design's, when it kept them
    measured = [] if not st.members else merge_members(
        [_measured_checks(st, sg, values, ml) for sg, ml in zip(fdfrc, st.members, strict=True)],
        [ml.source for ml in st.members])
    if g is None or (values.get("max_gain_bound") is None
                     and values.get("small_gain_margin") is None):
        return Certificate(tuple(checks + measured))
    # the bounds the design imposed are promises on the verification grid (the design enforces
    # them there, active at some grid points): checked where they were promised, sampled
    f_hz = st.hz(omv)
    _, _, sg_grid, fabs = fdfrc_small_gain(st, g_arr, n1)
    if values.get("max_gain_bound") is not None:
        checks.append(check_from_values(
            "max_gain", fabs, bound=float(values["max_gain_bound"]) + GAIN_TOL,
            frequency_hz=f_hz, other_axes={"d": dv},
            description=f"|F(e^jw, d)| <= {values['max_gain_bound']:g} (+{GAIN_TOL:g}) "
                        "(Theorem 1 assumes |F| <= 1) on the verification grid, where the "
                        "design imposed it"))
    if values.get("small_gain_margin") is not None:
        eps = float(values["small_gain_margin"])
        checks.append(check_from_values(
            "small_gain_margin", sg_grid, bound=1.0 - eps + GAIN_TOL, frequency_hz=f_hz,
            other_axes={"d": dv},
            description=f"FDFRC eq. (21) with margin: <= 1 - {eps:g} (+{GAIN_TOL:g}) on the "
                        "verification grid, where the design imposed it"))
    return Certificate(tuple(checks + measured))
