"""Factored forms of rational systems: zeros, poles and gain, and what is computed from them.

A high-rate loop is ill-conditioned as expanded polynomials: its poles crowd ``z = 1``
(the stage of Eielsen et al. [1]_ at 100 kHz has eight within 0.05 of it), so the coefficients of
``prod(z - p_i)`` lose the poles' digits, a polynomial evaluated near the cluster loses
the response's, and the ZOH numerator found as a difference of two characteristic
polynomials (:func:`scipy.signal.cont2discrete` through ``ss2tf``) loses everything but
its first few digits (docs/design-notes.md, *Conditioning*).  This module keeps the
factors instead:

* :func:`sections` pairs zeros and poles into real first- and second-order sections;
* :func:`cascade_state_space` realises them as a cascade of balanced sections, in which
  a structurally zero Markov parameter is exactly zero;
* :func:`zoh_zpk` samples a continuous system by a zero-order hold: the poles map exactly
  (``exp(p T_s)``), the zeros are the finite eigenvalues of the delta-operator pencil of
  the sampled cascade, the gain matches the sampled state space at one point;
* :func:`zpk_response` evaluates ``k prod(x - z_i) / prod(x - p_i)`` factor by factor.

Everything here is plain numpy/scipy.linalg: no polynomial of degree above two is formed.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
   control: application in nanopositioning".
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

__all__ = ["Factors", "cascade_state_space", "causal_response", "causal_sections",
           "closed_loop_poles", "conjugate_closed", "factors_from_values",
           "factors_to_values", "sections", "zoh_zpk", "zpk_response"]

Factors = tuple  # (zeros ndarray complex, poles ndarray complex, gain float)


def _clean(r, tol: float = 1e-12) -> np.ndarray:
    """Roots as a conjugate-closed complex array: near-real ones made real, pairs matched."""
    r = np.atleast_1d(np.asarray(r, dtype=complex))
    out = r.copy()
    small = np.abs(r.imag) <= tol * np.maximum(np.abs(r), 1.0)
    out[small] = r[small].real
    return out


def _pairs(r) -> tuple[list[complex], list[float]]:
    """Split conjugate-closed roots into upper-half-plane members and real roots."""
    r = _clean(r)
    real = np.sort(r[r.imag == 0].real)[::-1]
    upper = r[r.imag > 0]
    lower = r[r.imag < 0]
    if upper.size != lower.size:
        raise ValueError(f"roots are not closed under conjugation: {r.tolist()}")
    # order by modulus: sections pair near roots with near roots
    return sorted(upper.tolist(), key=lambda x: -abs(x)), real.tolist()


def _quads(r) -> list[np.ndarray]:
    """Monic real factors of degree 1 or 2 whose product has the roots ``r``."""
    upper, real = _pairs(r)
    out = [np.array([1.0, -2.0 * c.real, c.real**2 + c.imag**2]) for c in upper]
    while len(real) >= 2:
        a, b = real.pop(0), real.pop(0)
        out.append(np.array([1.0, -(a + b), a * b]))
    if real:
        out.append(np.array([1.0, -real[0]]))
    return out


def sections(zeros, poles, gain) -> list[tuple[np.ndarray, np.ndarray]]:
    """Real sections ``(num, den)`` (descending powers, each of degree <= 2) whose product is
    ``gain prod(x - z_i) / prod(x - p_i)``; the gain rides on the first section.

    Each section has at most as many zeros as poles when the whole system does; poles are
    paired by decreasing modulus and the zeros nearest to them go with them.

    Parameters
    ----------
    zeros, poles : array_like
    gain : float

    Examples
    --------
    >>> secs = sections([-1.0], [0.5 + 0.5j, 0.5 - 0.5j, 0.2], 2.0)
    >>> [(np.round(n, 6).tolist(), d.tolist()) for n, d in secs]
    [([1.442264, 1.442264], [1.0, -1.0, 0.5]), ([1.386709], [1.0, -0.2])]
    """
    dens = _quads(poles)
    nums = _quads(zeros)
    if not dens:
        dens = [np.array([1.0])]
    # put numerator factors on the sections, as many zeros as the section has poles
    out_n = [np.array([1.0]) for _ in dens]
    room = [d.size - 1 for d in dens]
    extra = np.array([1.0])
    for nf in nums:
        deg = nf.size - 1
        for i, rm in enumerate(room):
            if rm >= deg:
                out_n[i] = np.polymul(out_n[i], nf)
                room[i] -= deg
                break
        else:
            extra = np.polymul(extra, nf)
    if extra.size > 1:  # an improper remainder: on the first section
        out_n[0] = np.polymul(out_n[0], extra)
    # spread the gain so that every section has the same coefficient size |num|/|den|:
    # a cascade whose first section carries all of it (1e21 for the stage of Eielsen et al.
    # through its filters) has states of every magnitude, and its pencil loses the zeros' digits
    size = np.array([np.linalg.norm(n) / np.linalg.norm(d) for n, d in zip(out_n, dens,
                                                                          strict=True)])
    gain = float(gain)
    if gain == 0.0:
        return [(0.0 * out_n[0], dens[0])] + list(zip(out_n[1:], dens[1:], strict=True))
    each = np.exp((np.log(abs(gain)) + np.sum(np.log(size))) / len(dens))
    out_n = [n * (each / s) for n, s in zip(out_n, size, strict=True)]
    out_n[0] = np.sign(gain) * out_n[0]
    return list(zip(out_n, dens, strict=True))


def _root_groups(r) -> list[np.ndarray]:
    """Conjugate-closed groups of one or two roots (pairs first, then real roots by two)."""
    upper, real = _pairs(r)
    out = [np.array([c, np.conj(c)]) for c in upper]
    out += [np.array(real[i:i + 2], complex) for i in range(0, len(real), 2)]
    return out


def causal_sections(zeros, poles, gain) -> list[Factors]:
    """A causal filter ``gain prod(1 - z_i z^-1)/prod(1 - p_i z^-1)`` as a cascade of
    sections of at most two zeros and two poles each, ``[(zeros, poles, gain), ...]``.

    Each pole group takes the nearest remaining zero group (as :func:`scipy.signal.zpk2sos`
    pairs them), groups nearest the unit circle first; the gain is spread so that every
    section's coefficients ``|b|/|a|`` have the same size.  Run as a cascade, each section's
    rounding is that of a quadratic, where the expanded ``b/a`` of a high-rate inverse (its
    zeros crowding ``z = 1``) cancels 11 of its 16 digits at low frequencies.

    Parameters
    ----------
    zeros, poles : array_like
    gain : float

    Examples
    --------
    >>> secs = causal_sections([0.99, 0.98, 0.5], [0.2], 1.0)
    >>> [(s[0].real.tolist(), s[1].real.tolist()) for s in secs]
    [([0.5], [0.2]), ([0.99, 0.98], [])]
    >>> h = lambda f, x: np.prod([causal_response(*s, x) for s in f], axis=0)
    >>> x = np.exp(-1j * np.array([0.0, 0.3]))
    >>> bool(np.allclose(h(secs, x), causal_response([0.99, 0.98, 0.5], [0.2], 1.0, x)))
    True
    """
    zg = _root_groups(zeros)
    pg = _root_groups(poles)
    pg.sort(key=lambda g: -float(np.max(np.abs(g))))
    groups = []
    for p in pg:
        if zg:
            j = min(range(len(zg)), key=lambda i: float(np.min(np.abs(zg[i][:, None] - p))))
            groups.append((zg.pop(j), p))
        else:
            groups.append((np.zeros(0, complex), p))
    groups += [(z, np.zeros(0, complex)) for z in zg]
    if not groups:
        return [(np.zeros(0, complex), np.zeros(0, complex), float(gain))]
    size = np.array([np.linalg.norm(np.real(np.poly(z))) / np.linalg.norm(np.real(np.poly(p)))
                     for z, p in groups])
    gain = float(gain)
    if gain == 0.0:
        return [(z, p, 0.0) for z, p in groups]
    each = np.exp((np.log(abs(gain)) + np.sum(np.log(size))) / len(groups))
    out = [(z, p, float(each / s)) for (z, p), s in zip(groups, size, strict=True)]
    out[0] = (out[0][0], out[0][1], float(np.sign(gain)) * out[0][2])
    return out


def _section_ss(num, den):
    """A balanced realisation of one section ``num/den`` (degree <= 2, proper)."""
    num = np.asarray(num, float)
    den = np.asarray(den, float)
    n = den.size - 1
    if num.size > den.size:
        raise ValueError("section is improper")
    num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    den = den / den[0]
    d = num[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[d]])
    c = num[1:] - d * den[1:]  # strictly proper remainder, descending
    if n == 1:
        a = -den[1]
        g = np.sqrt(abs(c[0])) if c[0] != 0 else 1.0
        return (np.array([[a]]), np.array([[g]]), np.array([[c[0] / g]]), np.array([[d]]))
    a1, a0 = den[1], den[2]
    # controllable form x1' = x2, x2' = -a0 x1 - a1 x2 + u, y = c1 x2 + c0 x1 + d u,
    # with x2 scaled by w = sqrt(|a0|) so that both off-diagonal entries have modulus w
    w = np.sqrt(abs(a0)) if a0 != 0 else max(abs(a1), 1.0)
    A = np.array([[0.0, w], [-a0 / w, -a1]])
    B = np.array([[0.0], [1.0 / w]])
    C = np.array([[c[1], c[0] * w]])
    # balance input and output scale
    bn, cn = np.linalg.norm(B), np.linalg.norm(C)
    if bn > 0 and cn > 0:
        s = np.sqrt(cn / bn)
        B, C = B * s, C / s
    return A, B, C, np.array([[d]])


def cascade_state_space(zeros, poles, gain):
    """``(A, B, C, D)`` of the cascade of :func:`sections` (the first section first).

    Works for continuous and discrete systems alike (the realisation is algebraic).

    Parameters
    ----------
    zeros, poles : array_like
    gain : float

    Examples
    --------
    >>> A, B, C, D = cascade_state_space([], [-1.0, -2.0], 2.0)
    >>> bool(np.isclose((C @ np.linalg.solve(-A, B) + D)[0, 0], 1.0))  # DC gain 2/2
    True
    """
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.ones((1, 1))
    for num, den in sections(zeros, poles, gain):
        a2, b2, c2, d2 = _section_ss(num, den)
        n1, n2 = A.shape[0], a2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [b2 @ C, a2]])
        B = np.vstack([B, b2 @ D])
        C = np.hstack([d2 @ C, c2])
        D = d2 @ D
    return A, B, C, D


def zpk_response(zeros, poles, gain, x) -> np.ndarray:
    """``gain prod(x - z_i) / prod(x - p_i)`` at the points ``x``, factor by factor.

    Parameters
    ----------
    zeros, poles : array_like
    gain : float
    x : array_like

    Examples
    --------
    >>> complex(zpk_response([0.5], [0.25], 2.0, np.array([1.0]))[0])
    (1.3333333333333333+0j)
    """
    x = np.asarray(x, dtype=complex)
    h = np.full(x.shape, complex(gain))
    zeros = np.atleast_1d(np.asarray(zeros, complex))
    poles = np.atleast_1d(np.asarray(poles, complex))
    for i in range(max(zeros.size, poles.size)):  # alternate: no overflow for many factors
        if i < zeros.size:
            h = h * (x - zeros[i])
        if i < poles.size:
            with np.errstate(divide="ignore", invalid="ignore"):
                h = h / (x - poles[i])
    return h


def causal_response(zeros, poles, gain, zinv) -> np.ndarray:
    """``gain prod(1 - z_i zinv) / prod(1 - p_i zinv)`` at ``zinv = e^{-j omega}``, factor
    by factor (:func:`zpk_response` in powers of ``z^-1``: a causal filter's ``b(z^-1)/a(z^-1)``).

    Parameters
    ----------
    zeros, poles : array_like
    gain : float
    zinv : array_like

    Examples
    --------
    >>> complex(causal_response([0.5], [], 2.0, np.array([1.0]))[0])
    (1+0j)
    """
    zinv = np.asarray(zinv, dtype=complex)
    zeros = np.atleast_1d(np.asarray(zeros, complex))
    poles = np.atleast_1d(np.asarray(poles, complex))
    h = np.full(zinv.shape, complex(gain))
    for i in range(max(zeros.size, poles.size)):  # alternate: no overflow for many factors
        if i < zeros.size:
            h = h * (1.0 - zeros[i] * zinv)
        if i < poles.size:
            with np.errstate(divide="ignore", invalid="ignore"):
                h = h / (1.0 - poles[i] * zinv)
    return h


def factors_to_values(factors) -> dict:
    """JSON form of ``(zeros, poles, gain)``: roots as ``[re, im]`` pairs.

    Examples
    --------
    >>> v = factors_to_values(([0.5], [0.1 + 0.2j, 0.1 - 0.2j], 3.0))
    >>> v["poles"], factors_from_values(v)[2]
    ([[0.1, 0.2], [0.1, -0.2]], 3.0)
    """
    z, p, k = factors
    pairs = lambda r: [[float(x.real), float(x.imag)] for x in np.atleast_1d(  # noqa: E731
        np.asarray(r, complex))]
    return {"zeros": pairs(z), "poles": pairs(p), "gain": float(k)}


def factors_from_values(v: dict) -> Factors:
    """Inverse of :func:`factors_to_values`."""
    roots = lambda r: np.array([complex(a, b) for a, b in r], complex)  # noqa: E731
    return roots(v["zeros"]), roots(v["poles"]), float(v["gain"])


def transmission_zeros(A, B, C, D) -> np.ndarray:
    """Finite eigenvalues of the Rosenbrock pencil ``[[A, B], [C, D]] - x [[I, 0], [0, 0]]``."""
    n = A.shape[0]
    m = np.block([[A, B], [C, D]])
    e = np.zeros_like(m)
    e[:n, :n] = np.eye(n)
    alpha, beta = linalg.eig(m, e, right=False, homogeneous_eigvals=True)
    scale = max(np.linalg.norm(m, 1), 1.0)
    finite = np.abs(beta) > 1e-10 * np.abs(alpha) / scale if alpha.size else []
    z = alpha[finite] / beta[finite]
    return _clean(_conjugate_close(z))


def _conjugate_close(z) -> np.ndarray:
    """Make a computed root set exactly conjugate-closed (average each pair)."""
    z = np.asarray(z, complex)
    out, used = [], np.zeros(z.size, bool)
    for i in np.argsort(-np.abs(z.imag)):
        if used[i]:
            continue
        used[i] = True
        if abs(z[i].imag) <= 1e-9 * max(abs(z[i]), 1.0):
            out.append(complex(z[i].real))
            continue
        cand = [j for j in range(z.size) if not used[j]]
        j = min(cand, key=lambda k: abs(z[k] - np.conj(z[i]))) if cand else None
        if j is None:
            out.append(complex(z[i].real))
            continue
        used[j] = True
        mid = 0.5 * (z[i] + np.conj(z[j]))
        out.extend([mid, np.conj(mid)])
    return np.array(out, complex)


def conjugate_closed(r) -> np.ndarray:
    """Computed roots as an exactly conjugate-closed complex array (pairs averaged, near-real
    roots made real).

    Examples
    --------
    >>> conjugate_closed([1 + 1e-14j, 0.5 + 0.25j, 0.5 - 0.75j]).tolist()
    [(0.5-0.5j), (0.5+0.5j), (1+0j)]
    """
    return _clean(_conjugate_close(np.atleast_1d(np.asarray(r, complex))))


def zoh_zpk(zeros, poles, gain, ts: float) -> Factors:
    """Zero-order-hold sampling of ``gain prod(s - z_i)/prod(s - p_i)`` with period ``ts``.

    The poles map exactly, ``exp(p_i ts)``; the zeros are the finite zeros of the sampled
    cascade (:func:`cascade_state_space`) in the delta operator ``gamma = (z - 1)/ts``
    (``A_delta = A phi``, ``B_delta = phi B``, ``phi = sum (A ts)^k/(k+1)!``, from one matrix
    exponential), ``z = 1 + ts gamma``; the gain matches the sampled state space at a point
    of the unit circle away from every zero and pole.

    Parameters
    ----------
    zeros, poles : array_like
    gain : float
    ts : float

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
       control: application in nanopositioning".

    Examples
    --------
    The plant of Eielsen et al. [1]_ (Table 1) at 100 kHz: one sampling zero, near -1.

    >>> z, p, k = zoh_zpk([], [-72 + 4426.6j, -72 - 4426.6j], 2.17e6, 1e-5)
    >>> round(float(z[0].real), 6), bool(np.allclose(np.abs(p), np.exp(-72e-5)))
    (-0.99952, True)
    """
    zeros = _clean(zeros)
    poles = _clean(poles)
    if zeros.size > poles.size:
        raise ValueError(f"ZOH sampling needs a proper system, got {zeros.size} zeros and "
                         f"{poles.size} poles")
    A, B, C, D = cascade_state_space(zeros, poles, gain)
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, complex), np.zeros(0, complex), float(D[0, 0])
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = A * ts
    big[:n, n:] = np.eye(n)
    e = linalg.expm(big)
    phi = e[:n, n:]
    a_d = A @ phi        # (Ad - I)/ts
    b_d = phi @ B        # Bd/ts
    gam = transmission_zeros(a_d, b_d, C, D)
    zd = _clean(1.0 + ts * gam)
    pd = _clean(np.exp(poles * ts))
    # the gain: match C (gamma I - A_delta)^-1 B_delta + D at a clear point of the circle
    cand = np.exp(1j * np.linspace(0.1, np.pi - 0.1, 16))
    roots = np.concatenate([zd, pd])
    dist = np.array([np.min(np.abs(c - roots)) if roots.size else 1.0 for c in cand])
    z0 = cand[int(np.argmax(dist))]
    g0 = (z0 - 1.0) / ts
    h0 = (C @ np.linalg.solve(g0 * np.eye(n) - a_d, b_d) + D)[0, 0]
    k = h0 / zpk_response(zd, pd, 1.0, np.array([z0]))[0]
    return zd, pd, float(k.real)


def closed_loop_poles(plant_zpk, controller_zpk) -> np.ndarray:
    """Poles of the unity-feedback loop ``P C/(1 + P C)`` from the cascade realisations of
    ``P`` and ``C`` (eigenvalues of the closed loop's ``A``), never from ``den_P den_C +
    num_P num_C``.

    Parameters
    ----------
    plant_zpk, controller_zpk : tuple
    """
    ap, bp, cp, dp = cascade_state_space(*plant_zpk)
    ac, bc, cc, dc = cascade_state_space(*controller_zpk)
    # u = C(r - y), y = P u: with feedthrough, solve the algebraic loop
    f = 1.0 + float(dp[0, 0] * dc[0, 0])
    if abs(f) < 1e-14:
        raise ValueError("the loop 1 + P C is singular at infinity (algebraic loop)")
    # y = cp xp + dp u; u = cc xc + dc (r - y)
    # => u = (cc xc - dc cp xp)/f + ..., y = (cp xp + dp cc xc)/f
    ny = np.hstack([cp, dp @ cc]) / f
    nu = np.hstack([-dc @ cp, cc]) / f
    top = np.hstack([ap, np.zeros((ap.shape[0], ac.shape[0]))]) + bp @ nu
    bot = np.hstack([np.zeros((ac.shape[0], ap.shape[0])), ac]) - bc @ ny
    a_cl = np.vstack([top, bot])
    if a_cl.size == 0:
        return np.zeros(0, complex)
    return _clean(_conjugate_close(np.linalg.eigvals(a_cl)))
