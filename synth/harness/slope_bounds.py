"""Slope bounds: a frequency response on a grid with a bound of its slope on every interval.

A certificate over the continuum needs, between two neighbouring grid points, a bound of how
far a response can move.  An :class:`Enclosure` holds a complex function's values on an
increasing grid ``omega`` (rad/sample) and a bound ``slope[i]`` of ``|df/d omega|`` on each
interval ``[omega_i, omega_{i+1}]``.  From them, with ``h_i`` the interval's length, every point
is within ``h_i/2`` of an end, so ``sup |f| <= max(|f_i|, |f_{i+1}|) + slope_i h_i/2`` and
``inf |f| >= min(|f_i|, |f_{i+1}|) - slope_i h_i/2`` (:meth:`Enclosure.sup`,
:meth:`Enclosure.inf`).  One combinator carries the bounds through sums, products and
quotients::

    |(f + g)'| <= |f'| + |g'|
    |(f g)'|   <= |f'| sup|g| + sup|f| |g'|
    |(f / g)'| <= (|f'| sup|g| + sup|f| |g'|) / inf|g|^2

Sources: a polynomial in ``z^-1`` (:func:`synth.harness.continuum.rational_slope_bounds`), a
root factor ``1 - r z^-1`` (slope ``|r|``: a rational filter's denominator is a product of
them, which stays tight near poles close to the circle where the coefficients of the
expanded polynomial would not), an ``N``-sample delay (slope ``N``), and a state space
``C (zI - A)^-1 B + D`` (:func:`state_space_slopes`, from the resolvent).
:func:`small_gain_enclosure` assembles ``h - N_f Gamma`` of a plug-in loop, whose modulus is
:func:`synth.harness.small_gain`, with the delay common to ``h`` and ``N_f`` removed: it has
modulus 1, and its slope (the period ``N``) would otherwise dominate every bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..factored import causal_response
from ..result import Check
from .continuum import _refine_1d, rational_slope_bounds
from .plugin_loop import PluginLoop
from .splitting import split_cells

__all__ = ["Enclosure", "bounded_continuum_check", "small_gain_enclosure",
           "state_space_slopes"]


def _clean(s) -> np.ndarray:
    s = np.asarray(s, dtype=float)
    return np.where(np.isnan(s), np.inf, s)


@dataclass(frozen=True)
class Enclosure:
    """Values of a complex function on ``omega`` and a slope bound on each interval.

    Attributes
    ----------
    omega : ndarray, shape (n,)
        Increasing grid (rad/sample).
    values : ndarray of complex, shape (n,)
    slope : ndarray, shape (n - 1,)
        Bound of ``|df/d omega|`` on each interval (``inf``: no bound).

    Examples
    --------
    ``f = 0.5 e^{-j omega}`` has slope 0.5; ``1/(1 - f)`` stays within its bounds:

    >>> import numpy as np
    >>> w = np.linspace(0, np.pi, 9)
    >>> f = Enclosure.root_factor(0.5, w)                 # 1 - 0.5 e^{-j omega}
    >>> g = 1.0 / f
    >>> bool(np.allclose(g.values, 1 / (1 - 0.5 * np.exp(-1j * w))))
    True
    >>> float(f.slope[0]), round(float(g.sup()[0]), 3)  # max |g| = 2, at omega = 0
    (0.5, 2.608)
    """

    omega: np.ndarray
    values: np.ndarray
    slope: np.ndarray

    # -- constructors ------------------------------------------------------------------------
    @classmethod
    def constant(cls, c, omega) -> Enclosure:
        w = np.asarray(omega, dtype=float)
        return cls(w, np.full(w.shape, complex(c)), np.zeros(max(w.size - 1, 0)))

    @classmethod
    def delay(cls, n: int, omega) -> Enclosure:
        """``z^-n = e^{-j omega n}``: slope ``|n|``."""
        w = np.asarray(omega, dtype=float)
        return cls(w, np.exp(-1j * w * n), np.full(max(w.size - 1, 0), float(abs(n))))

    @classmethod
    def polynomial(cls, b, omega) -> Enclosure:
        """``b(z^-1) = sum_k b_k z^-k`` with real ``b``.

        Two slope bounds, the smaller kept: from the coefficients (on the circle ``b(z^-1)``
        is the conjugate of ``sum_k b_k z^k``: :func:`rational_slope_bounds` of ``b``
        reversed), and from the factors ``b_0 z^-k prod (1 - r_i z^-1)`` over the roots by
        the product rule -- tight near roots close to the circle, where the coefficients
        cancel -- used on the intervals whose ends the factors reproduce (to 1e-8, or to the
        rounding of evaluating the coefficients, ``16 n eps sum |b_k|``, when they cancel).
        """
        w = np.asarray(omega, dtype=float)
        b = np.atleast_1d(np.asarray(b, dtype=float))
        vals = np.polyval(b[::-1], np.exp(-1j * w))
        if w.size < 2:
            return cls(w, vals, np.zeros(0))
        slope = rational_slope_bounds(b[::-1], [1.0], w)[1]
        nz = np.flatnonzero(b)
        if nz.size > 1:
            k = int(nz[0])
            c = b[k:nz[-1] + 1]
            f = cls.constant(c[0], w)
            for r in np.roots(c):
                f = f * cls.root_factor(r, w)
            f = f.delayed(k) if k else f
            # to 1e-8, or within the rounding of the coefficients' sum itself
            tol = 1e-8 * np.abs(vals) + 16 * b.size * np.finfo(float).eps * np.abs(b).sum()
            ok = np.abs(f.values - vals) <= tol
            use = ok[:-1] & ok[1:]
            slope = np.where(use, np.minimum(slope, f.slope), slope)
        return cls(w, vals, slope)

    @classmethod
    def root_factor(cls, r, omega) -> Enclosure:
        """``1 - r z^-1``: slope ``|r|``."""
        w = np.asarray(omega, dtype=float)
        return cls(w, 1.0 - r * np.exp(-1j * w), np.full(max(w.size - 1, 0), float(abs(r))))

    @classmethod
    def rational(cls, b, a, omega) -> Enclosure:
        """``b(z^-1)/a(z^-1)`` (real, powers of ``z^-1``): the quotient of two
        :meth:`polynomial` s; the values are those of ``b/a`` themselves."""
        w = np.asarray(omega, dtype=float)
        b, a = np.atleast_1d(np.asarray(b, float)), np.atleast_1d(np.asarray(a, float))
        if a.size == 1:
            return cls.polynomial(b / a[0], w)
        out = cls.polynomial(b, w) / cls.polynomial(a, w)
        z1 = np.exp(-1j * w)
        return cls(w, np.polyval(b[::-1], z1) / np.polyval(a[::-1], z1), out.slope)

    # -- bounds ------------------------------------------------------------------------------
    @property
    def h(self) -> np.ndarray:
        return np.diff(self.omega)

    def sup(self) -> np.ndarray:
        """Upper bound of ``|f|`` on each interval."""
        a = np.abs(self.values)
        with np.errstate(invalid="ignore", over="ignore"):
            return _clean(np.maximum(a[:-1], a[1:]) + self.slope * self.h / 2)

    def inf(self) -> np.ndarray:
        """Lower bound of ``|f|`` on each interval (``>= 0``)."""
        a = np.abs(self.values)
        with np.errstate(invalid="ignore", over="ignore"):
            lo = np.minimum(a[:-1], a[1:]) - self.slope * self.h / 2
        return np.where(np.isnan(lo), 0.0, np.maximum(lo, 0.0))

    # -- the combinator ----------------------------------------------------------------------
    def _lift(self, o) -> Enclosure:
        return o if isinstance(o, Enclosure) else Enclosure.constant(o, self.omega)

    def __add__(self, o) -> Enclosure:
        o = self._lift(o)
        return Enclosure(self.omega, self.values + o.values, _clean(self.slope + o.slope))

    __radd__ = __add__

    def __neg__(self) -> Enclosure:
        return Enclosure(self.omega, -self.values, self.slope)

    def __sub__(self, o) -> Enclosure:
        return self + (-self._lift(o))

    def __rsub__(self, o) -> Enclosure:
        return self._lift(o) - self

    def __mul__(self, o) -> Enclosure:
        if not isinstance(o, Enclosure):
            return Enclosure(self.omega, self.values * o, self.slope * abs(o))
        with np.errstate(invalid="ignore", over="ignore"):
            s = self.slope * o.sup() + self.sup() * o.slope
        return Enclosure(self.omega, self.values * o.values, _clean(s))

    __rmul__ = __mul__

    def __truediv__(self, o) -> Enclosure:
        o = self._lift(o)
        lo = o.inf()
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            s = np.where(lo > 0, (self.slope * o.sup() + self.sup() * o.slope)
                         / np.maximum(lo, 1e-300) ** 2, np.inf)
            v = self.values / o.values
        return Enclosure(self.omega, v, _clean(s))

    def __rtruediv__(self, o) -> Enclosure:
        return self._lift(o) / self

    def delayed(self, n: int) -> Enclosure:
        """``z^-n f``."""
        return self * Enclosure.delay(n, self.omega)


def state_space_slopes(A, B, C, omega) -> np.ndarray:
    """Slope bounds of every entry of ``C (zI - A)^-1 B`` on each interval of ``omega``.

    Three bounds, the smallest kept on each interval (all hold):

    * modal: with ``A = V Lambda V^-1`` (when ``cond(V) < 1e8``) the entry is ``sum_i
      r_i/(z - lambda_i)``, so its slope is at most ``sum_i |r_i| / (min_e |z_e - lambda_i| -
      h/2)^2`` (``z_e`` the interval's ends: a point of the interval is within ``h/2`` of
      one);
    * resolvent: ``d/d omega [C R B] = -j z C R^2 B`` with ``R(z) = (zI - A)^-1``, and for
      ``|z - z_e| <= delta = h/2`` ``R(z) = R(z_e) (I + (z - z_e) R(z_e))^-1``, so ``|C_i R^2
      B_k| <= ||C_i R(z_e)|| ||R(z_e) B_k|| / (1 - delta ||R(z_e)||)^2`` while ``delta
      ||R(z_e)|| < 1`` (``A`` balanced first: a diagonal similarity keeps the response);
    * zero-pole form: :func:`_zpk_slopes`.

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
    from scipy.linalg import eigvals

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
            zeros = zeros[np.isfinite(zeros) & (np.abs(zeros) < 1e4 * (1 + np.abs(A).max()))]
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
            ok = np.abs(f.values - ref) <= 1e-4 * np.abs(ref) + 1e-9 * np.abs(ref[i])
            out[o, k] = np.where(ok[:-1] & ok[1:], f.slope, np.inf)
    return out


def _modal_slopes(A, B, C, w) -> np.ndarray:
    lam, v = np.linalg.eig(A)
    out = np.full((C.shape[0], B.shape[1], w.size - 1), np.inf)
    if np.linalg.cond(v) >= 1e12:
        return out
    res = np.abs((C @ v).T[:, :, None] * np.linalg.solve(v, B)[:, None, :])  # (n, out, in)
    z = np.exp(1j * w)
    dist = np.abs(z[:, None] - lam[None, :])                                  # (n_w, n)
    lo = np.minimum(dist[:-1], dist[1:]) - (np.diff(w) / 2)[:, None]
    with np.errstate(divide="ignore"):
        inv2 = np.where(lo > 0, 1.0 / np.maximum(lo, 1e-300) ** 2, np.inf)    # (n_w-1, n)
    with np.errstate(invalid="ignore"):
        s = np.einsum("ci,iok->okc", inv2, res)
    return _clean(s)


def _resolvent_slopes(A, B, C, w) -> np.ndarray:
    from scipy.linalg import matrix_balance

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
                         / np.maximum(fac, 1e-300)[None, None] ** 2, np.inf)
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


def _grid_bounds(upper_of):
    """``upper_of`` (interval bounds on one increasing grid) as the ``bounds`` of
    :func:`synth.harness.splitting.split_cells`: the rows are bounded in one call on their
    concatenation (the intervals joining two rows are dropped); ``nan`` becomes ``inf``."""
    def bounds(points):
        ub = np.append(np.asarray(upper_of(points.ravel()), dtype=float), np.nan)
        ub = ub.reshape(points.shape)[:, :-1]
        return np.where(np.isnan(ub), np.inf, ub)
    return bounds


def bounded_continuum_check(name: str, fun, upper_of, *, bound: float, omega,
                            fs_hz: float, description: str = "", levels: int = 5) -> Check:
    """A check over the whole band from a function and a bound of it on every interval.

    Like :func:`synth.harness.continuum.continuum_check`, for a function that is not a
    product of moduli of rational factors: ``upper_of(grid)`` returns an upper bound of
    ``fun`` on each interval of an increasing grid (e.g. :meth:`Enclosure.sup` of
    :func:`small_gain_enclosure`).  Intervals whose bound reaches ``bound`` are split and
    bounded again (:func:`synth.harness.splitting.split_cells`, at most 4000 a level, the
    rest keeping their bound).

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
    w = np.asarray(omega, dtype=float)
    v = np.asarray(fun(w), dtype=float)
    if not np.all(np.isfinite(v)):
        return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                     grid_points=int(v.size), description=description, grid_value=np.inf,
                     bound_between_points=None, proven=False)
    grid_value = float(v.max())
    w_best, value = _refine_1d(fun, w, v)
    top, _ = split_cells(_grid_bounds(upper_of), w, threshold=bound, levels=levels,
                         max_cells=4000)
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(w_best * fs_hz / (2 * np.pi)),
                 grid_points=int(v.size), description=description, grid_value=grid_value,
                 bound_between_points=top - grid_value,
                 proven=bool(np.isfinite(top) and top < bound))
