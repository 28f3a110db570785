"""The LP FIR variable-fractional-delay (Farrow) filter ``F(z, d)`` and its WLS designs.

``F(z, d) = sum_{n=N1}^{N2} sum_{k=0}^{K} g(n, k) d^k z^-n`` (Li et al. [1]_ eq. 2-5)
approximates ``H(omega, d) = A(omega) e^{-j omega d}`` on ``omega_i = i pi/S_omega``,
``d_j = j/S_d``.  With ``R, I, P, Q`` of eq. (9-12) and ``D = [d_j^k]`` the weighted
least-squares error is (eq. 13-14)

.. math::  E(G) = \\|R - P G D^T\\|_F^2 + \\|I - Q G D^T\\|_F^2 .

Two solutions of it here (the convex form, with bounds and the minimax objective, is
:func:`synth.filters.farrow_cvxpy.g_cvxpy`):

* :func:`g_paper` -- eq. (16) as printed, with the explicit inverses of ``P^T P + Q^T Q``
  and ``D^T D`` (``cond(D^T D) ~ 4.5e14`` for K = 10, S_d = 100: it lands above the optimum);
* :func:`g_closed_form` -- QR of ``D = Q_d R_d``: with ``H = G R_d^T`` the problem splits
  into ``min ||[P; Q] H - [R; I] Q_d||`` (lstsq), then ``G = H R_d^{-T}`` (triangular solve).

The specification (:class:`VFDFilterSpec`) is read from a problem file's ``[filter]`` table
by :func:`parse_filter`; :func:`filter_sizes` estimates the memory of its design and
verification grids.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

from ..certify.grid import refine_count
from ..problem.guards import Size, array_bytes, largest
from ..problem.reader import Reader

__all__ = ["VFDFilterSpec", "parse_filter", "filter_sizes", "DESIRED_KINDS", "OBJECTIVES",
           "D_FACTOR", "design_grid", "verification_grids", "desired_magnitude",
           "wls_matrices", "vfd_taps", "vfd_response", "wls_error", "minimax_error", "g_paper",
           "reduced_wls", "g_closed_form"]

#: Named desired magnitudes per band (a number is a constant magnitude).
DESIRED_KINDS = ("unity", "q", "zero")
#: Objectives of the F(z, d) design.
OBJECTIVES = ("wls", "minimax")
#: Verification grid density in d (the omega factor is the harness's DENSITY = 8).
D_FACTOR = 4
#: Band edges are lowered by this (in fractions of pi) so that a grid point on an edge, up to
#: rounding, falls in the band above it.
_EDGE_TOL = 1e-12


@dataclass(frozen=True)
class VFDFilterSpec:
    """The LP FIR-VFDF specification (Li et al. [1]_ eq. 2-14, Sec. II-D).

    Attributes
    ----------
    length : int
        ``L = N2 - N1 + 1`` (6 in the paper).
    n1 : int
        ``N1`` (-1 in the paper); ``N2 = N1 + L - 1``.
    k : int
        ``K``, the degree of the coefficient polynomials in ``d`` (eq. 3; 10).
    s_omega, s_d : int
        Grid sizes: ``omega_i = i pi / S_omega``, ``d_j = j / S_d`` (eq. 6; 100, 100).
    band_edges : tuple of float
        Interior band edges in fractions of ``pi``, increasing (paper: 0.32, 0.99 for the
        pass-, transition- and stopband ``[0, 0.32)``, ``[0.32, 0.99)``, ``[0.99, 1]``).
    weights : tuple of float
        ``W(omega)`` per band (paper: ``100^2 : 1 : 50^2``).
    desired : tuple
        Desired magnitude ``A(omega)`` per band: ``"unity"`` (1), ``"zero"`` (0),
        ``"q"`` (``|q(e^{j omega})| = cos^2(omega/2)`` of ``q(z) = 0.25 z^-1 + 0.5 + 0.25 z``,
        the filter the paper's design approximates, Sec. II-D) or a constant.
    objective : {"wls", "minimax"}
        Weighted least squares (eq. 6) or the weighted Chebyshev error.
    max_gain : float or None
        ``|F(e^{j omega}, d)| <= max_gain`` on the verification grid (Theorem 1 assumes 1).
    small_gain_margin : float or None
        ``eps`` of ``|F| |1 - kc B_u B_f / beta^2| <= 1 - eps`` for all ``omega, d`` (eq. 21-22).

    Examples
    --------
    >>> VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...               ("unity", "q", "zero")).n2
    4
    """

    length: int
    n1: int
    k: int
    s_omega: int
    s_d: int
    band_edges: tuple
    weights: tuple
    desired: tuple
    objective: str = "wls"
    max_gain: float | None = None
    small_gain_margin: float | None = None

    @property
    def n2(self) -> int:
        return self.n1 + self.length - 1


def _desired(r: Reader, nb: int) -> tuple:
    """The ``desired`` key: one name of :data:`DESIRED_KINDS` or number >= 0 per band."""
    raw = r.value("desired", ["unity"] + ["q"] * (nb - 2) + ["zero"] if nb > 1 else ["unity"],
                  kind="list[str or float]", choices=DESIRED_KINDS,
                  doc="or a number >= 0; one entry per band")
    if not isinstance(raw, list) or len(raw) != nb:
        raise r.error("desired", f"expected a list of {nb} entries (one per band), got {raw!r}")
    desired = []
    for i, v in enumerate(raw):
        if isinstance(v, str):
            if v not in DESIRED_KINDS:
                raise r.error("desired", f"item {i}: expected one of {DESIRED_KINDS} or a "
                                         f"number, got {v!r}")
            desired.append(v)
        elif isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) \
                and v >= 0:
            desired.append(float(v))
        else:
            raise r.error("desired", f"item {i}: expected a name or a non-negative number, "
                                     f"got {v!r}")
    return tuple(desired)


def parse_filter(r: Reader) -> VFDFilterSpec:
    """Read a ``[filter]`` table (see :class:`VFDFilterSpec`).

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The table: ``length, n1, K, s_omega, s_d, band_edges, weights, desired``, and
        optionally ``objective, max_gain, small_gain_margin``; finished here (unknown keys
        are errors).

    Returns
    -------
    VFDFilterSpec

    Raises
    ------
    synth.ProblemError
        Naming the key at fault.

    Examples
    --------
    >>> from synth.problem.reader import Reader
    >>> fs = parse_filter(Reader({"length": 6, "n1": -1, "K": 10, "s_omega": 100,
    ...                           "s_d": 100, "band_edges": [0.32, 0.99],
    ...                           "weights": [1e4, 1.0, 2500.0]}, "<dict>", "filter"))
    >>> fs.desired, fs.n2
    (('unity', 'q', 'zero'), 4)
    """
    length = r.int("length", min=1)
    n1 = r.int("n1")
    k = r.int("K", min=0)
    s_omega = r.int("s_omega", min=2)
    s_d = r.int("s_d", min=1)
    if k >= s_d:
        raise r.error("K", f"expected K < s_d = {s_d} (D^T D is singular otherwise, seed 000 "
                           f"Appendix B), got K = {k}")
    if 2 * length > 2 * (s_omega + 1):
        raise r.error("length", f"expected at most {s_omega + 1} taps for s_omega = {s_omega}, "
                                f"got {length}")
    edges = r.floats("band_edges", min_length=0, increasing=True)
    if np.any(edges <= 0) or np.any(edges >= 1):
        raise r.error("band_edges", f"expected fractions of pi strictly inside (0, 1), got "
                                    f"{edges.tolist()}")
    nb = edges.size + 1
    weights = r.floats("weights", length=nb, positive=True)
    desired = _desired(r, nb)
    objective = r.str("objective", "wls", choices=OBJECTIVES)
    max_gain = r.float("max_gain", None, positive=True)
    margin = r.float("small_gain_margin", None, min=0.0, below=1.0)
    r.finish()
    return VFDFilterSpec(length, n1, k, s_omega, s_d, tuple(edges.tolist()),
                         tuple(weights.tolist()), desired, objective, max_gain, margin)


def filter_sizes(filt: VFDFilterSpec, prefix: str = "filter") -> list[Size]:
    """The WLS matrix of eq. (6)-(16) and the verification grids of ``F(z, d)``.

    Design: ``(S_omega + 1)(S_d + 1)`` rows by ``L (K + 1)`` columns (float64).
    Certificate: ``(8 S_omega + 1) x (4 S_d + 1)`` complex responses, four alive at once.

    Parameters
    ----------
    filt : VFDFilterSpec
    prefix : str
        The problem-file table of ``filt``, for the key an estimate names.

    Returns
    -------
    list of synth.problem.guards.Size

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                    ("unity", "q", "zero"))
    >>> [s.bytes for s in filter_sizes(fs)] == [101 * 101 * 66 * 8, 4 * 801 * 401 * 16]
    True
    """
    n_w, n_d = filt.s_omega + 1, filt.s_d + 1
    cols = filt.length * (filt.k + 1)
    key = largest({f"{prefix}.s_omega": n_w, f"{prefix}.s_d": n_d})
    return [Size(key, array_bytes(n_w, n_d, cols, itemsize=8),
                 f"the WLS design matrix of F(z, d) ({n_w} x {n_d} grid x {cols} unknowns)"),
            Size(key, 4 * array_bytes(8 * filt.s_omega + 1, 4 * filt.s_d + 1),
                 f"the F(z, d) verification grid ({8 * filt.s_omega + 1} x "
                 f"{4 * filt.s_d + 1})")]


def design_grid(spec: VFDFilterSpec) -> tuple[np.ndarray, np.ndarray]:
    """``omega_i = i pi / S_omega`` and ``d_j = j / S_d`` (Li et al. [1]_ eq. 6).

    Parameters
    ----------
    spec : VFDFilterSpec

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 2, 4, 2, (0.5,), (1.0, 1.0), ("unity", "zero"))
    >>> [x.tolist() for x in design_grid(fs)][1]
    [0.0, 0.5, 1.0]
    """
    return (np.arange(spec.s_omega + 1) * np.pi / spec.s_omega,
            np.arange(spec.s_d + 1) / spec.s_d)


def verification_grids(spec: VFDFilterSpec) -> tuple[np.ndarray, np.ndarray]:
    """8x denser in omega and 4x in d than :func:`design_grid` (same end points).

    Parameters
    ----------
    spec : VFDFilterSpec

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                    ("unity", "q", "zero"))
    >>> [x.size for x in verification_grids(fs)]
    [801, 401]
    """
    return (np.linspace(0.0, np.pi, refine_count(spec.s_omega + 1)),
            np.linspace(0.0, 1.0, refine_count(spec.s_d + 1, D_FACTOR)))


def desired_magnitude(spec: VFDFilterSpec, omega) -> tuple[np.ndarray, np.ndarray]:
    """``A(omega)`` and ``W(omega)`` per band (Li et al. [1]_ Sec. II-D).

    A band is ``[edge_{b-1}, edge_b)`` in fractions of ``pi`` (the last one closed).
    ``"q"`` is ``|q(e^{j omega})| = cos^2(omega/2)`` of ``q(z) = 0.25 z^-1 + 0.5 + 0.25 z``.

    Parameters
    ----------
    spec : VFDFilterSpec
    omega : array_like
        Frequencies (rad/sample).

    Examples
    --------
    >>> s = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                ("unity", "q", "zero"))
    >>> a, w = desired_magnitude(s, np.pi * np.array([0.0, 0.5, 1.0]))
    >>> a.round(6).tolist(), w.tolist()
    ([1.0, 0.5, 0.0], [10000.0, 1.0, 2500.0])
    """
    omega = np.asarray(omega, dtype=float)
    band = np.searchsorted(np.asarray(spec.band_edges) - _EDGE_TOL, omega / np.pi,
                           side="right")
    a = np.empty(omega.shape)
    for b, kind in enumerate(spec.desired):
        m = band == b
        if kind == "unity":
            a[m] = 1.0
        elif kind == "zero":
            a[m] = 0.0
        elif kind == "q":
            a[m] = np.cos(omega[m] / 2) ** 2
        else:
            a[m] = float(kind)
    return a, np.asarray(spec.weights, dtype=float)[band]


def wls_matrices(spec: VFDFilterSpec):
    """``R, I, P, Q, D`` of Li et al. [1]_ eq. (9-12), on :func:`design_grid`.

    Parameters
    ----------
    spec : VFDFilterSpec

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                    ("unity", "q", "zero"))
    >>> [m.shape for m in wls_matrices(fs)]
    [(101, 101), (101, 101), (101, 6), (101, 6), (101, 11)]
    """
    om, d = design_grid(spec)
    a, w = desired_magnitude(spec, om)
    sw = np.sqrt(w)
    n = np.arange(spec.n1, spec.n2 + 1)
    R = (sw * a)[:, None] * np.cos(np.outer(om, d))
    I = (sw * a)[:, None] * np.sin(np.outer(om, d))  # noqa: E741 (the paper's name)
    P = sw[:, None] * np.cos(np.outer(om, n))
    Q = sw[:, None] * np.sin(np.outer(om, n))
    D = d[:, None] ** np.arange(spec.k + 1)
    return R, I, P, Q, D


def vfd_taps(G, d: float) -> np.ndarray:
    """``f_n(d) = sum_k g(n, k) d^k``, ``n = N1..N2`` (Li et al. [1]_ eq. 3).

    Parameters
    ----------
    G : array_like, shape (L, K + 1)
        Coefficients ``g(n, k)``.
    d : float
        Fractional delay (samples).

    Examples
    --------
    >>> vfd_taps(np.array([[0.0, 1.0], [1.0, -1.0]]), 0.25).tolist()   # 0.25 z + 0.75
    [0.25, 0.75]
    """
    G = np.asarray(G, dtype=float)
    return G @ (float(d) ** np.arange(G.shape[1]))


def vfd_response(G, n1: int, omega, d) -> np.ndarray:
    """``F(e^{j omega}, d)`` on a grid, shape ``(len(omega), len(d))`` (Li et al. [1]_ eq. 4).

    Parameters
    ----------
    G : array_like, shape (L, K + 1)
        Coefficients ``g(n, k)``.
    n1 : int
        ``N1``, the power of ``z^-1`` of the first row of ``G``.
    omega : array_like
        Frequencies (rad/sample).
    d : array_like
        Fractional delays (samples).

    Examples
    --------
    >>> G = np.array([[0.0, 1.0], [1.0, -1.0]])          # F = d z + (1 - d): linear interp.
    >>> bool(np.allclose(vfd_response(G, -1, [0.0], [0.3]), 1.0))
    True
    """
    G = np.asarray(G, dtype=float)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    d = np.atleast_1d(np.asarray(d, dtype=float))
    n = np.arange(n1, n1 + G.shape[0])
    return np.exp(-1j * np.outer(omega, n)) @ G @ (d[None, :] ** np.arange(G.shape[1])[:, None])


def _errors(G, spec: VFDFilterSpec) -> np.ndarray:
    om, d = design_grid(spec)
    a, w = desired_magnitude(spec, om)
    h = a[:, None] * np.exp(-1j * np.outer(om, d))
    return np.sqrt(w)[:, None] * (vfd_response(G, spec.n1, om, d) - h)


def wls_error(G, spec: VFDFilterSpec) -> float:
    """``E(G)`` of Li et al. [1]_ eq. (6), evaluated from ``F`` directly on the design grid.

    Parameters
    ----------
    G : array_like, shape (L, K + 1)
        Coefficients ``g(n, k)``.
    spec : VFDFilterSpec
    """
    return float(np.sum(np.abs(_errors(G, spec)) ** 2))


def minimax_error(G, spec: VFDFilterSpec) -> float:
    """``max_{i,j} W^{1/2}(omega_i) |F(e^{j omega_i}, d_j) - H(omega_i, d_j)|``.

    Parameters
    ----------
    G : array_like, shape (L, K + 1)
        Coefficients ``g(n, k)``.
    spec : VFDFilterSpec
    """
    return float(np.max(np.abs(_errors(G, spec))))


def g_paper(spec: VFDFilterSpec) -> np.ndarray:
    """Eq. (16) exactly as printed: ``(P^T P + Q^T Q)^-1 (P^T R + Q^T I) D (D^T D)^-1``.

    Parameters
    ----------
    spec : VFDFilterSpec
    """
    R, I, P, Q, D = wls_matrices(spec)  # noqa: E741
    return np.linalg.inv(P.T @ P + Q.T @ Q) @ (P.T @ R + Q.T @ I) @ D @ np.linalg.inv(D.T @ D)


def reduced_wls(spec: VFDFilterSpec):
    """``[P; Q]``, ``[R; I] Q_d``, ``Q_d``, ``R_d`` and ``||[R; I](1 - Q_d Q_d^T)||^2``.

    The WLS problem after the QR factorisation ``D = Q_d R_d`` (``H = G R_d^T``):
    ``E = ||[P; Q] H - [R; I] Q_d||^2 + const``.

    Parameters
    ----------
    spec : VFDFilterSpec
    """
    R, I, P, Q, D = wls_matrices(spec)  # noqa: E741
    qd, rd = np.linalg.qr(D)
    a = np.vstack([P, Q])
    rhs = np.vstack([R, I])
    b = rhs @ qd
    const = float(np.sum(rhs ** 2) - np.sum(b ** 2))
    return a, b, qd, rd, const


def g_closed_form(spec: VFDFilterSpec) -> np.ndarray:
    """The WLS optimum by QR of ``D`` and least squares (numerically sound form of eq. 16).

    Parameters
    ----------
    spec : VFDFilterSpec

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                    ("unity", "q", "zero"))
    >>> round(wls_error(g_closed_form(fs), fs), 4)   # docs/tasks/vfd.md: 1192.4315199
    1192.4315
    """
    a, b, _, rd, _ = reduced_wls(spec)
    h = np.linalg.lstsq(a, b, rcond=None)[0]
    return solve_triangular(rd, h.T, lower=False).T
