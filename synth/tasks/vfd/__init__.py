"""Task ``vfd``: the LP FIR variable-fractional-delay filter of fractional RC (seed 000).

Seed 000 (Li, Chen, Aphale, Zhu, "Fractional repetitive control of nanopositioning stages
for high-speed scanning using low-pass FIR variable fractional delay filter").  The design
is the matrix ``G`` of ``F(z, d) = sum_n sum_k g(n, k) d^k z^-n`` (eq. 2-5) by weighted
least squares (eq. 6-16); the evaluation compares PI, RC, LIFRC and FDFRC (Table I) on the
plant of eq. (26): sensitivity (Fig. 6) and steady-state triangle tracking (Table II).

Methods
-------
``"cvxpy"`` (default)
    The WLS objective in the QR-reduced form (docs/design-notes.md), solved by Clarabel through
    :func:`synth.solve.solve`; the only method that takes ``max_gain``,
    ``small_gain_margin`` and ``objective = "minimax"``.
``"closed_form"``
    The same WLS optimum by QR of ``D`` and least squares.
``"paper"``
    Eq. (16) as printed, with explicit inverses (kept for comparison).

Options
-------
:data:`OPTIONS`, passed to :func:`setup`; the first three override the ``[filter]`` keys of
the problem file, the last two its ``[evaluation]`` keys.

``max_gain`` (float) -- ``|F| <= max_gain`` on the verification grid.
``small_gain_margin`` (float) -- eq. (21) as a constraint with margin ``eps``.
``objective`` ({"wls", "minimax"}).
``simulate`` (bool) -- run the time simulations of the sweep (default: the problem file).
``scans`` (list of float) -- evaluate only these scan frequencies (Hz).

Flow (:mod:`synth.tasks.contract`): :func:`setup` applies the options and builds the
:class:`~synth.tasks.vfd.schemes.LoopSetup`; :func:`design` solves for ``G``;
:func:`certificate` checks eq. (21) and (23) and the bounds stored in the values;
:func:`evaluate` runs the Table II sweep.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from ...harness.steady_state import sample_period
from ..contract import Solution, check_options
from .certify import certificate, fdfrc_small_gain
from .evaluate import evaluate
from .inputs import sizes as sizes
from .inputs import validate as validate
from .plot import plot
from .schemes import LoopSetup
from .spec import OBJECTIVES, VFDFilterSpec, VFDSpec, parse_spec
from .wls import g_closed_form, g_cvxpy, g_paper, minimax_error, wls_error

TASK = "vfd"
METHODS = ("cvxpy", "closed_form", "paper")
OPTIONS = {
    "max_gain": "|F(e^jw, d)| <= max_gain on the verification grid (method 'cvxpy' only)",
    "small_gain_margin": "eq. (21) as a constraint, |F (1 - kc z^m C_i T)| <= 1 - eps, "
                         "eps in [0, 1) (method 'cvxpy' only)",
    "objective": "'wls' (eq. 6) or 'minimax' (weighted Chebyshev; method 'cvxpy' only)",
    "simulate": "run the time simulations of the sweep (bool; default [evaluation] simulate)",
    "scans": "evaluate only these scan frequencies (list of Hz below Nyquist)",
}

#: Read by ``evaluate`` only (the task contract): a batch shares one design and certificate
#: among problem files that differ only here, e.g. a scan-rate sweep.
EVALUATION_KEYS = ("evaluation",)

__all__ = ["TASK", "METHODS", "OPTIONS", "EVALUATION_KEYS", "VFDSpec", "VFDFilterSpec",
           "parse_spec", "setup", "design", "certificate", "evaluate", "plot", "export_tables",
           "filter_spec_with", "rc_chains"]

#: The options that override ``[filter]`` keys.
_FILTER_OPTIONS = ("max_gain", "small_gain_margin", "objective")


def filter_spec_with(spec: VFDFilterSpec, **changes) -> VFDFilterSpec:
    """``spec`` with the given fields replaced (validated).

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                    ("unity", "q", "zero"))
    >>> filter_spec_with(fs, max_gain=1.0).max_gain
    1.0
    >>> filter_spec_with(fs, small_gain_margin=1.5)
    Traceback (most recent call last):
    ...
    ValueError: small_gain_margin: expected a number in [0, 1), got 1.5
    """
    if "objective" in changes and changes["objective"] not in OBJECTIVES:
        raise ValueError(f"objective: expected one of {OBJECTIVES}, got {changes['objective']!r}")
    g = changes.get("max_gain")
    if g is not None and (isinstance(g, bool) or not isinstance(g, int | float)
                          or not np.isfinite(g) or not g > 0):
        raise ValueError(f"max_gain: expected a positive number, got {g!r}")
    eps = changes.get("small_gain_margin")
    if eps is not None and (isinstance(eps, bool) or not isinstance(eps, int | float)
                            or not 0 <= eps < 1):
        raise ValueError(f"small_gain_margin: expected a number in [0, 1), got {eps!r}")
    return dataclasses.replace(spec, **changes)


def _scans(scans, fs_hz: float):
    """The ``scans`` option validated: positive scan rates below Nyquist (Hz)."""
    if scans is None:
        return None
    try:
        f = np.asarray(scans, dtype=float).ravel()
    except (TypeError, ValueError):
        f = None
    if f is None or np.ndim(scans) != 1 or f.size == 0 or not np.all(np.isfinite(f)) \
            or np.any(f <= 0) or np.any(f >= fs_hz / 2):
        raise ValueError(f"scans: expected a non-empty list of scan frequencies in (0, "
                         f"{fs_hz / 2:g}) Hz, got {scans!r}")
    for x in f.tolist():
        try:
            sample_period(fs_hz, x)
        except ValueError as exc:  # the exact steady state needs a finite sample period
            raise ValueError(f"scans: {x!r} Hz has no sample period for the exact steady "
                             f"state ({exc})") from None
    return f.tolist()


def setup(spec: VFDSpec, **options) -> LoopSetup:
    """The :class:`~synth.tasks.vfd.schemes.LoopSetup` of ``spec`` with ``options`` applied.

    Parameters
    ----------
    spec : VFDSpec
    **options
        See :data:`OPTIONS`; ``max_gain``, ``small_gain_margin`` and ``objective`` replace
        the ``[filter]`` keys when given (None removes a bound), ``simulate`` and ``scans``
        the ``[evaluation]`` ones.

    Raises
    ------
    TypeError
        An unknown option.
    ValueError
        An option out of range (the message names it).
    synth.ProblemError
        Unstable PI loop, or a plant without a model.
    """
    check_options(sys.modules[__name__], options)
    fs = filter_spec_with(spec.filter, **{k: options[k] for k in _FILTER_OPTIONS
                                          if k in options})
    sim = options.get("simulate")
    if sim is not None and not isinstance(sim, bool | np.bool_):
        raise ValueError(f"simulate: expected a bool, got {sim!r}")
    return LoopSetup(dataclasses.replace(spec, filter=fs),
                     simulate=None if sim is None else bool(sim),
                     scans=_scans(options.get("scans"), spec.fs_hz))


def _bound(st: LoopSetup, fs: VFDFilterSpec):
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


def _measured_points(st: LoopSetup, fs: VFDFilterSpec):
    """Eq. (21) with margin on the measured loop as extra constraint points (item 3 of issue
    13): ``|F(e^jw, d)| <= (1 - eps)/|1 - kc z^m C_i T|``, worst over each disc, at the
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


def design(st: LoopSetup, *, method: str = "cvxpy", solver: str = "CLARABEL",
           solver_options=None) -> Solution:
    """Design ``G`` of ``F(z, d)`` (see the module docstring).

    Parameters
    ----------
    st : LoopSetup
        From :func:`setup`.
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
    extra = {}
    if method == "paper":
        G, status = g_paper(fs), "optimal"
    elif method == "closed_form":
        G, status = g_closed_form(fs), "optimal"
    else:
        res = g_cvxpy(fs, solver=solver, solver_options=solver_options, objective=fs.objective,
                      bound=_bound(st, fs), extra_points=_measured_points(st, fs))
        G, status = res.G, res.status
        extra = {"iterations": res.iterations, "constraint_points": res.constraint_points,
                 "solver_seconds": res.solver_seconds}
        if _measured_points(st, fs) is not None:
            sources = [ml.source for ml in st.members]
            extra["constrained_on_measurement"] = sources[0] if len(sources) == 1 else sources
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
        omv, dv, sg, fabs = fdfrc_small_gain(st, G, fs.n1)
        i, j = np.unravel_index(np.argmax(fabs), fabs.shape)
        values.update({
            "G": G, "max_gain": float(fabs[i, j]),
            "max_gain_at": {"frequency_hz": float(st.hz(omv[i])), "d": float(dv[j])},
            "small_gain_max": float(sg.max()),
            "wls_error": wls_error(G, fs), "minimax_error": minimax_error(G, fs)})
        if st.members:  # the worst member's for a family (kept for the certificate)
            values["small_gain_max_measured"] = max(float(sg.max())
                                                    for sg in st.fdfrc_measured(G, fs.n1))
        objective = values["wls_error"] if fs.objective == "wls" else values["minimax_error"]
    msg = {"infeasible": "no F(z,d) of this length meets the bounds on the verification grid "
                         "(lower small_gain_margin or raise max_gain)"}.get(status, "")
    return Solution(values=values, status=status, objective=objective, message=msg)


def export_tables(design_dict: dict):
    """Tables ``G`` (L x (K+1)), ``q_taps``, ``ci_b``, ``ci_a`` and the delays as metadata."""
    v = design_dict["design"]
    tables = {"G": np.asarray(v["G"], dtype=float), "q_taps": np.asarray(v["q_taps"], float),
              "ci_b": np.asarray(v["inverse"]["b"], float),
              "ci_a": np.asarray(v["inverse"]["a"], float)}
    meta = {"fs_hz": v["fs_hz"], "n1": v["n1"], "m": v["inverse"]["m"], "kc": v["kc"],
            "note": "f_n(d) = sum_k G[n - n1][k] d^k; FDFRC: N~ = floor(fs/f_d), d = fs/f_d - N~; "
                    "RC path kc z^-(N~ + n1 - m) f(z) C_i(z) / (1 - z^-(N~ + n1) f(z)) "
                    "(seed 000 Fig. 1, eq. 18)",
            "table_notes": {
                "G": "g(n, k) of F(z, d) = sum_n sum_k g(n, k) d^k z^-n, rows n = n1..n2, "
                     "columns k = 0..K (seed 000 eq. 2-3), designed by eq. (6)-(16)",
                "q_taps": "zero-phase low-pass q(z) of RC and LIFRC, taps n = -(L-1)/2.. "
                          "(seed 000 Table I)",
                "ci_b": "numerator of C_i, the ZPETC inverse of T (seed 000 eq. 17-18), "
                        "powers of z^-1; z^m C_i T = B_u B_f / beta^2 (eq. 22)",
                "ci_a": "denominator of C_i (seed 000 eq. 17-18), powers of z^-1"}}
    return tables, meta


def _scan(spec, scan_hz):
    """``scan_hz``, or the first of ``[evaluation] scan_hz`` (ValueError naming the key)."""
    if scan_hz is not None:
        return float(scan_hz)
    ev = spec.evaluation
    if not ev or not ev.get("scan_hz"):
        raise ValueError("scan_hz: the problem has no [evaluation] scan_hz; pass scan_hz")
    return float(ev["scan_hz"][0])


def rc_chains(design_dict: dict, *, scan_hz: float | None = None, n: int | None = None):
    """The RC paths of FDFRC, LIFRC and RC at ``scan_hz`` (:class:`synth.rc_chain.RCChain`).

    The loops are :meth:`LoopSetup.plugin_loop` of the stored design, the ones the
    evaluation simulates; FDFRC's two stages carry F(z,d) as Farrow matrices (``G`` and
    ``G`` convolved with ``C_i``'s numerator) so the exported C sets ``d`` at run time.

    Parameters
    ----------
    design_dict : dict
        ``Design.to_dict()`` (read back from JSON).
    scan_hz : float, optional
        Default: the first ``[evaluation] scan_hz``.
    n : int, optional
        Unused (no scheme of this task has a gain schedule).

    Returns
    -------
    dict
        ``{"FDFRC": RCChain, "LIFRC": ..., "RC": ...}`` (FDFRC only when ``G`` was found).
    """
    from ...problem import load_problem
    from ...rc_chain import RCChain, farrow_convolve
    from .schemes import scheme_filter

    del n
    p = load_problem(design_dict["problem"]["raw"],
                     source=design_dict["problem"].get("source"))
    st = setup(p.spec)
    spec, v = st.spec, design_dict["design"]
    scan = _scan(spec, scan_hz)
    G = None if v.get("G") is None else np.asarray(v["G"], dtype=float)
    inv = st.inverse
    out = {}
    for name in ("FDFRC", "LIFRC", "RC"):
        if name == "FDFRC" and G is None:
            continue
        filt = scheme_filter(name, spec.fs_hz / scan, q_taps=spec.q_taps, G=G,
                             n1_vfd=spec.filter.n1, lagrange_order=spec.lagrange_order)
        f_note = {"FDFRC": "F(z,d) = sum_n sum_k G[n][k] d^k z^-n (seed 000 eq. 2-3)",
                  "LIFRC": "F = L(z,d) q(z), Lagrange (seed 000 eq. 24-25)",
                  "RC": "F = q(z), the zero-phase low-pass"}[name]
        farrow = {} if name != "FDFRC" else {("rc", 0): G,
                                             ("rc", 1): farrow_convolve(G, inv.b)}
        out[name] = RCChain(
            scheme=name, loop=st.plugin_loop(filt), scan_hz=scan, n_tilde=filt.delay,
            d=filt.d, m=inv.m, farrow=farrow,
            notes={("rc", 0): f"internal model 1/(1 - F z^-N~), {f_note} (seed 000 Fig. 1)",
                   ("rc", 1): f"kc z^m C_i F z^-N~: C_i the ZPETC of T (seed 000 eq. 17-18), "
                              f"kc = {st.kc:g}"},
            equation="L = kc z^m C_i F z^-N~ / (1 - F z^-N~) (seed 000 Fig. 1, eq. 19)")
    return out
