"""The design step of ``vfd``: ``G`` of ``F(z, d)`` by the method asked for.

``closed_form`` and ``paper`` are :func:`synth.filters.farrow.g_closed_form` and
:func:`~synth.filters.farrow.g_paper`; ``cvxpy`` is :func:`synth.filters.farrow_cvxpy.g_cvxpy`
with the bounds of the setup: ``|F| <= max_gain`` and the small-gain condition (21) with
margin as ``|F| <= (1 - eps)/|1 - kc z^m C_i T|`` (:func:`_bound`), and, with a measured plant,
the same condition on the loop closed on the data at the measured frequencies
(:func:`_measured_points`).  The values hold ``G`` and what the certificate and the exports
read (Li et al. [1]_).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np

from ...filters.farrow import VFDFilterSpec, g_closed_form, g_paper, minimax_error, wls_error
from ...filters.farrow_cvxpy import g_cvxpy
from ..contract import Solution
from .certify import fdfrc_small_gain
from .setup import Setup

__all__ = ["design"]


def _bound(st: Setup, fs: VFDFilterSpec):
    """``omega -> b(omega)`` of the ``[filter]`` bounds on the verification grid, or ``None``:
    ``max_gain`` and eq. (21) with margin ``(1 - eps)/|1 - kc z^m C_i T|``."""
    if fs.max_gain is None and fs.small_gain_margin is None:
        return None

    def bound(omega):
        b = np.full(np.shape(omega), np.inf)
        if fs.max_gain is not None:
            b = np.minimum(b, fs.max_gain)
        if fs.small_gain_margin is not None:
            with np.errstate(divide="ignore"):
                b = np.minimum(b, (1.0 - fs.small_gain_margin) / st.loop_factor(omega))
        return b

    return bound


def _measured_points(st: Setup, fs: VFDFilterSpec):
    """Eq. (21) with margin on the measured loop as extra constraint points:
    ``|F(e^jw, d)| <= (1 - eps)/|1 - kc z^m C_i T|``, worst over each disc, at the
    measured frequencies; ``None`` without a margin or a measurement.  A family gives every
    member's points; where members share a frequency the tightest bound is the constraint
    (``F`` does not depend on the plant: one constraint per member there is their minimum)."""
    if fs.small_gain_margin is None or not st.members:
        return None
    with np.errstate(divide="ignore"):
        parts = [(ml.omega, (1.0 - fs.small_gain_margin) / ml.worst) for ml in st.members]
    if len(parts) == 1:
        return parts[0]
    w = np.concatenate([p[0] for p in parts])
    b = np.concatenate([p[1] for p in parts])
    order = np.lexsort((b, w))
    w, b = w[order], b[order]
    first = np.r_[True, np.diff(w) > 0]
    return w[first], b[first]  # sorted by bound within a frequency: the first is the minimum


def _solve(st: Setup, fs: VFDFilterSpec, method: str, solver: str, solver_options):
    """``(G, status, extra values)`` of ``method`` (``G`` None when the solve failed)."""
    if method == "paper":
        return g_paper(fs), "optimal", {}
    if method == "closed_form":
        return g_closed_form(fs), "optimal", {}
    res = g_cvxpy(fs, solver=solver, solver_options=solver_options, objective=fs.objective,
                  bound=_bound(st, fs), extra_points=_measured_points(st, fs))
    extra = {"iterations": res.iterations, "constraint_points": res.constraint_points,
             "solver_seconds": res.solver_seconds}
    if _measured_points(st, fs) is not None:
        sources = [ml.source for ml in st.members]
        extra["constrained_on_measurement"] = sources[0] if len(sources) == 1 else sources
    return res.G, res.status, extra


def _filter_values(st: Setup, G, fs: VFDFilterSpec) -> dict:
    """What the design's ``G`` achieves: max ``|F|`` and eq. (21) on the verification grid,
    the WLS and minimax errors (and eq. 21 on the measured loop, worst member's)."""
    omv, dv, sg, fabs = fdfrc_small_gain(st, G, fs.n1)
    i, j = np.unravel_index(np.argmax(fabs), fabs.shape)
    out = {"G": G, "max_gain": float(fabs[i, j]),
           "max_gain_at": {"frequency_hz": float(st.hz(omv[i])), "d": float(dv[j])},
           "small_gain_max": float(sg.max()),
           "wls_error": wls_error(G, fs), "minimax_error": minimax_error(G, fs)}
    if st.members:  # the worst member's for a family (kept for the certificate)
        out["small_gain_max_measured"] = max(w.maximum
                                             for w in st.fdfrc_measured_worst(G, fs.n1))
    return out


def design(st: Setup, *, method: str = "cvxpy", solver: str = "CLARABEL",
           solver_options=None) -> Solution:
    """Design ``G`` of ``F(z, d)`` (see the module docstring).

    Parameters
    ----------
    st : Setup
        From :func:`synth.tasks.vfd.setup.setup`.
    method : {"cvxpy", "closed_form", "paper"}
    solver : str
    solver_options : dict, optional

    Returns
    -------
    Solution
        ``values``: ``G`` (rows n = N1..N2, columns k = 0..K, monomial basis in d; None when
        the solve failed), ``n1``, the bounds asked for (``max_gain_bound``,
        ``small_gain_margin``), ``max_gain`` (max |F| on the verification grid),
        ``wls_error``, ...; ``objective``: the WLS or minimax error.

    Raises
    ------
    ValueError
        Constraints or minimax with a method other than ``"cvxpy"``.
    """
    spec, fs = st.spec, st.spec.filter
    constrained = fs.max_gain is not None or fs.small_gain_margin is not None
    if method != "cvxpy" and (constrained or fs.objective != "wls"):
        raise ValueError(f"method {method!r} solves the unconstrained WLS problem only; "
                         "max_gain, small_gain_margin and objective='minimax' need "
                         "method='cvxpy'")
    G, status, extra = _solve(st, fs, method, solver, solver_options)
    if st.model_fit is not None:  # a stage known only by its data: the ZPETC is of a fit
        extra["model_fit"] = st.model_fit
    values = {"G": None, "n1": fs.n1, "n2": fs.n2, "K": fs.k, "length": fs.length,
              "objective_kind": fs.objective, "max_gain_bound": fs.max_gain,
              "small_gain_margin": fs.small_gain_margin, "kc": spec.kc,
              "q_taps": spec.q_taps, "fs_hz": spec.fs_hz,
              "inverse": {"b": st.inverse.b, "a": st.inverse.a, "m": st.inverse.m,
                          "n_u": st.inverse.n_u, "n_c": st.inverse.n_c, "r": st.inverse.r,
                          "beta": st.inverse.beta}, **extra}
    objective = None
    if G is not None:
        values.update(_filter_values(st, G, fs))
        objective = values["wls_error"] if fs.objective == "wls" else values["minimax_error"]
    msg = {"infeasible": "no F(z,d) of this length meets the bounds on the verification grid "
                         "(lower small_gain_margin or raise max_gain)"}.get(status, "")
    return Solution(values=values, status=status, objective=objective, message=msg)
