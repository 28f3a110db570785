"""Slope bounds of a state space and of a plug-in loop's small gain, as :class:`Enclosure` s.

A certificate over the continuum needs, between two neighbouring grid points, a bound of how
far a response can move: an :class:`~synth.certify.enclosure.Enclosure` (values on a grid and
a slope bound on every interval, with the combinator of sums, products and quotients).  Here
are its sources beyond polynomials and root factors: a state space ``C (zI - A)^-1 B + D``
(:func:`state_space_slopes`, from the modal form, the resolvent and the zero-pole form) and
a plug-in loop, :func:`small_gain_enclosure`, which assembles ``h - N_f Gamma``, whose
modulus is :func:`synth.harness.small_gain`, with the delay common to ``h`` and ``N_f``
removed: it has modulus 1, and its slope (the period ``N``) would otherwise dominate every
bound.  :func:`bounded_continuum_check` proves a check with such a bound
(:func:`synth.certify.continuum.continuum_check` with ``upper_of``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigvals, matrix_balance

from ..factored import causal_response
from ..harness.plugin_loop import PluginLoop
from ..result import Check
from .continuum import TINY, UPPER_OF_LEVELS, continuum_check, rational_slope_bounds
from .enclosure import Enclosure, nan_to_inf

__all__ = ["bounded_continuum_check", "small_gain_enclosure", "state_space_slopes"]

#: The modal bound is used when the eigenvector matrix is better conditioned than this.
MODAL_COND_MAX = 1e12
#: The zero-pole form is used on the intervals where it reproduces the state space's values
#: to ``ZPK_RTOL`` (relative) plus ``ZPK_ATOL_PEAK`` of the largest value (far down the
#: roll-off the solve itself is no more accurate).
ZPK_RTOL, ZPK_ATOL_PEAK = 1e-4, 1e-9
#: Eigenvalues of the Rosenbrock pencil beyond ``ZPK_INFINITE_ZERO (1 + max |A|)`` are
#: infinite zeros.
ZPK_INFINITE_ZERO = 1e4


def state_space_slopes(A, B, C, omega) -> np.ndarray:
    """Slope bounds of every entry of ``C (zI - A)^-1 B`` on each interval of ``omega``.

    Three bounds, the smallest kept on each interval (all hold):

    * modal: with ``A = V Lambda V^-1`` (when ``cond(V) <`` :data:`MODAL_COND_MAX`) the
      entry is ``sum_i r_i/(z - lambda_i)``, so its slope is at most ``sum_i |r_i| /
      (min_e |z_e - lambda_i| - h/2)^2`` (``z_e`` the interval's ends: a point of the
      interval is within ``h/2`` of one);
    * resolvent: ``d/d omega [C R B] = -j z C R^2 B`` with ``R(z) = (zI - A)^-1``, and for
      ``|z - z_e| <= delta = h/2`` ``R(z) = R(z_e) (I + (z - z_e) R(z_e))^-1``, so ``|C_i R^2
      B_k| <= ||C_i R(z_e)|| ||R(z_e) B_k|| / (1 - delta ||R(z_e)||)^2`` while ``delta
      ||R(z_e)|| < 1`` (``A`` balanced first: a diagonal similarity keeps the response);
    * zero-pole form: :func:`_zpk_slopes`.

    Parameters
    ----------
    A, B, C : array_like
        The discrete state space.
    omega : array_like
        Increasing grid, rad/sample.

    Returns
    -------
    ndarray, shape (n_out, n_in, len(omega) - 1)
        ``inf`` where neither bound applies (a pole within ``h/2`` of the interval).

    Examples
    --------
    ``1/(z - 0.5)``: slope ``1/|z - 0.5|^2 <= 4``:

    >>> import numpy as np
    >>> s = state_space_slopes([[0.5]], [[1.0]], [[1.0]], np.linspace(0, np.pi, 1001))
    >>> bool(4.0 <= s.max() < 4.03)
    True
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    w = np.asarray(omega, dtype=float)
    if A.shape[0] == 0 or w.size < 2:
        return np.zeros((C.shape[0], B.shape[1], max(w.size - 1, 0)))
    return np.minimum(np.minimum(_modal_slopes(A, B, C, w), _resolvent_slopes(A, B, C, w)),
                      _zpk_slopes(A, B, C, w))


def _zpk_slopes(A, B, C, w) -> np.ndarray:
    """Each entry in zero-pole form, ``k z^(n_z - n_p) prod (1 - z_i/z) / prod (1 - p_i/z)``
    (poles the eigenvalues of ``A``, zeros the finite generalized eigenvalues of the
    Rosenbrock pencil, ``k`` matched at the largest value), bounded by the product rule on
    the root factors -- tight where the modal residues cancel, e.g. far down a steep
    roll-off; ``inf`` on the intervals where the form does not reproduce the state space's
    values to 1e-4 (plus 1e-9 of the largest: far down the roll-off the solve itself is no
    more accurate).  Eigenvalues of the pencil beyond ``1e4 (1 + max |A|)`` are infinite
    zeros."""
    n = A.shape[0]
    out = np.full((C.shape[0], B.shape[1], w.size - 1), np.inf)
    z = np.exp(1j * w)
    poles = np.linalg.eigvals(A)
    direct = np.einsum("oi,wij->woj", C, np.linalg.solve(
        z[:, None, None] * np.eye(n)[None] - A[None], np.broadcast_to(B, (w.size, *B.shape))))
    for k in range(B.shape[1]):
        for o in range(C.shape[0]):
            pencil = np.block([[A, B[:, k:k + 1]], [C[o:o + 1], np.zeros((1, 1))]])
            e_mat = np.zeros((n + 1, n + 1))
            e_mat[:n, :n] = np.eye(n)
            with np.errstate(divide="ignore", invalid="ignore"):
                zeros = eigvals(pencil, e_mat)
            zeros = zeros[np.isfinite(zeros)
                          & (np.abs(zeros) < ZPK_INFINITE_ZERO * (1 + np.abs(A).max()))]
            f = Enclosure.delay(poles.size - zeros.size, w)
            for r in zeros:
                f = f * Enclosure.root_factor(r, w)
            for p in poles:
                f = f / Enclosure.root_factor(p, w)
            ref = direct[:, o, k]
            i = int(np.argmax(np.abs(ref)))
            if not np.abs(f.values[i]) > 0:
                continue
            f = f * (ref[i] / f.values[i])
            ok = np.abs(f.values - ref) <= ZPK_RTOL * np.abs(ref) + ZPK_ATOL_PEAK * np.abs(ref[i])
            out[o, k] = np.where(ok[:-1] & ok[1:], f.slope, np.inf)
    return out


def _modal_slopes(A, B, C, w) -> np.ndarray:
    lam, v = np.linalg.eig(A)
    out = np.full((C.shape[0], B.shape[1], w.size - 1), np.inf)
    if np.linalg.cond(v) >= MODAL_COND_MAX:
        return out
    res = np.abs((C @ v).T[:, :, None] * np.linalg.solve(v, B)[:, None, :])  # (n, out, in)
    z = np.exp(1j * w)
    dist = np.abs(z[:, None] - lam[None, :])                                  # (n_w, n)
    lo = np.minimum(dist[:-1], dist[1:]) - (np.diff(w) / 2)[:, None]
    with np.errstate(divide="ignore"):
        inv2 = np.where(lo > 0, 1.0 / np.maximum(lo, TINY) ** 2, np.inf)    # (n_w-1, n)
    with np.errstate(invalid="ignore"):
        s = np.einsum("ci,iok->okc", inv2, res)
    return nan_to_inf(s)


def _resolvent_slopes(A, B, C, w) -> np.ndarray:
    n = A.shape[0]
    A, (t, _) = matrix_balance(A, permute=False, separate=True)
    B, C = B / t[:, None], C * t[None, :]
    z = np.exp(1j * w)
    M = z[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B, (w.size, *B.shape)))            # R B
    Y = np.linalg.solve(np.swapaxes(M, 1, 2),
                        np.broadcast_to(C.T, (w.size, *C.T.shape)))            # (C R)^T
    r = 1.0 / np.linalg.svd(M, compute_uv=False)[:, -1]
    xn = np.linalg.norm(X, axis=1)                                             # (n_w, n_in)
    yn = np.linalg.norm(Y, axis=1)                                             # (n_w, n_out)
    delta = np.diff(w) / 2
    out = None
    for e in (slice(None, -1), slice(1, None)):
        fac = 1.0 - delta * r[e]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(fac[None, None] > 0, yn[e].T[:, None, :] * xn[e].T[None, :, :]
                         / np.maximum(fac, TINY)[None, None] ** 2, np.inf)
        out = s if out is None else np.maximum(out, s)
    return out


def _factor_product(roots, lead: float, w) -> Enclosure:
    """``lead prod(1 - r_i z^-1)`` by the product rule on its root factors."""
    out = Enclosure.constant(lead, w)
    for r in roots:
        out = out * Enclosure.root_factor(r, w)
    return out


def _stage_rational(s, omega) -> Enclosure:
    """``b(z^-1)/a(z^-1)`` of one stage.

    A stage kept in factors (:meth:`~synth.harness.stages.Stage.from_factors`) is enclosed
    from them: the values factor by factor, as its ``frequency_response`` computes them, the
    slopes the smaller of the product rule on its root factors and the coefficient bound of
    its ``b``, ``a`` -- the roots of its expanded ``b`` are not recomputed (``np.roots`` of
    the compose stage's ``b`` loses up to 12 digits, docs/design-notes.md, *Conditioning:
    where polynomials remain*).  Any other stage: :meth:`Enclosure.rational`.
    """
    if getattr(s, "factors", None) is None:
        return Enclosure.rational(s.b, s.a, omega)
    zeros, poles, gain = s.factors
    w = np.asarray(omega, dtype=float)
    num = _factor_product(zeros, gain, w)
    den = _factor_product(poles, 1.0, w)
    if w.size >= 2:
        num = Enclosure(w, num.values, np.minimum(
            num.slope, rational_slope_bounds(np.asarray(s.b, float)[::-1], [1.0], w)[1]))
        den = Enclosure(w, den.values, np.minimum(
            den.slope, rational_slope_bounds(np.asarray(s.a, float)[::-1], [1.0], w)[1]))
    return Enclosure(w, causal_response(zeros, poles, gain, np.exp(-1j * w)),
                     (num / den).slope)


def _chain(stages, omega) -> tuple[Enclosure, int]:
    """The product of ``stages`` without their delays, and the sum of the delays."""
    out, delay = Enclosure.constant(1.0, omega), 0
    for s in stages:
        out = out * (_stage_rational(s, omega) * s.final_gain)
        delay += s.delay
    return out, delay


def small_gain_enclosure(loop: PluginLoop, omega) -> Enclosure:
    """An :class:`Enclosure` of ``h - N_f Gamma`` of a plug-in loop up to a pure delay:
    ``|values| = small_gain(loop, omega)``.

    ``h`` (the loop stage's open response), ``N_f`` (the filter stages) and ``E``, ``M``
    come stage by stage (:meth:`Enclosure.rational`, or a stage's factors when it keeps
    them); the delay common to ``h`` and ``N_f``
    (the period, typically) is left out -- a factor of modulus 1 -- and the rest enters as
    :meth:`Enclosure.delayed`; ``Gamma = E Y_w - M U_w`` from the baseline loop's responses
    (values :meth:`PluginLoop.baseline_responses`, slopes :func:`state_space_slopes` of
    :meth:`PluginLoop.baseline_state_space`).

    Parameters
    ----------
    loop : synth.harness.PluginLoop
        The plug-in loop.
    omega : array_like
        Increasing grid, rad/sample.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space, small_gain
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=100, gain=0.5), Stage.loop(delay=100)],
    ...                   fs_hz=50e3)
    >>> w = np.linspace(0, np.pi, 257)
    >>> e = small_gain_enclosure(loop, w)
    >>> bool(np.allclose(np.abs(e.values), small_gain(loop, w))), bool(e.slope.max() < 6)
    (True, True)
    """
    w = np.asarray(omega, dtype=float)
    loops = [s for s in loop.rc if s.kind == "loop"]
    if len(loops) > 1:
        raise ValueError(f"loop: expected at most one loop stage in the RC chain, got "
                         f"{len(loops)}")
    nf, d_nf = _chain([s for s in loop.rc if s.kind == "filter"], w)
    if loops:
        h, d_h = _chain(loops, w)
        common = min(d_h, d_nf)
        h = h.delayed(d_h - common)
    else:
        h, common = Enclosure.constant(0.0, w), d_nf
    nf = nf.delayed(d_nf - common)
    e, d_e = _chain(loop.rc_input, w)
    e = e.delayed(d_e)
    if loop.rc_feedback is None:
        m = Enclosure.constant(0.0, w)
    else:
        m, d_m = _chain(loop.rc_feedback, w)
        m = m.delayed(d_m)
    ss = loop.baseline_state_space()
    slopes = state_space_slopes(ss.A, ss.B, ss.C, w)
    b = loop.baseline_responses(w)
    if loop.inject == "reference":
        yw, uw = Enclosure(w, b["T0"], slopes[0, 0]), Enclosure(w, b["U0"], slopes[1, 0])
    else:
        yw, uw = Enclosure(w, b["Pd"], slopes[0, 1]), Enclosure(w, b["Su"], slopes[1, 1])
    return h - nf * (e * yw - m * uw)


def bounded_continuum_check(name: str, fun, upper_of, *, bound: float, omega,
                            fs_hz: float, description: str = "",
                            levels: int = UPPER_OF_LEVELS) -> Check:
    """A check over the whole band from a function and a bound of it on every interval:
    :func:`synth.certify.continuum.continuum_check` with ``upper_of``.

    Parameters
    ----------
    name : str
    fun : callable
        ``fun(omega) -> values`` (vectorised, real, ``>= 0``).
    upper_of : callable
        ``upper_of(grid)``: an upper bound of ``fun`` on each interval of an increasing grid
        (e.g. :meth:`~synth.certify.enclosure.Enclosure.sup` of
        :func:`small_gain_enclosure`).  Intervals whose bound reaches ``bound`` are split and
        bounded again (:func:`synth.certify.splitting.split_cells`, at most
        :data:`~synth.certify.continuum.UPPER_OF_MAX_CELLS` a level, the rest keeping their
        bound).
    bound : float
    omega : array_like
        The verification grid in rad/sample, increasing.
    fs_hz : float
    description : str
    levels : int
        The splitting levels.

    Returns
    -------
    Check
        ``value`` the refined worst value (``>= grid_value``, the grid maximum),
        ``bound_between_points`` the largest interval bound minus ``grid_value``, ``proven``
        whether that bound is below ``bound``.

    Examples
    --------
    ``|1 - 0.5 e^{-j omega}|`` (slope 0.5) stays below 1.6 over the band:

    >>> import numpy as np
    >>> f = lambda w: np.abs(1 - 0.5 * np.exp(-1j * np.asarray(w)))
    >>> up = lambda w: np.maximum(f(w)[:-1], f(w)[1:]) + 0.5 * np.diff(w) / 2
    >>> c = bounded_continuum_check("x", f, up, bound=1.6, omega=np.linspace(0, np.pi, 9),
    ...                             fs_hz=2 * np.pi)
    >>> c.proven, round(c.value, 9), round(c.grid_value, 9)
    (True, 1.5, 1.5)
    """
    return continuum_check(name, fun, bound=bound, omega=omega, fs_hz=fs_hz,
                           upper_of=upper_of, levels=levels, description=description)
