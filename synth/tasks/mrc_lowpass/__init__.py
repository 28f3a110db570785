"""Task ``mrc_lowpass``: modified repetitive control with a cutoff-maximised low-pass q(z).

Seed 001 (Li, Gu, Yang, Zhu, "High-speed tracking of a nanopositioning stage
using modified repetitive control", IEEE T-ASE 2015).  The design is eq. (21):
maximise the cutoff of ``q = (a z^-1 + b + a z)^i`` (eq. 10) under the stability
bound (12), the robust-stability bound (18) and a roll-off, for ``i = 1..i_max``;
beyond the seed, a general zero-phase FIR of length ``2M + 1`` under the same
bounds.  Evaluation: PI, CRC and MRC tracking triangles with hysteresis and
ambient noise (Table I, Fig. 11) and recovering from impulses (Fig. 12).

Methods
-------
``"cvxpy"``
    One LP in ``a`` per ``i`` (Clarabel by default), through :func:`synth.solve.solve`.
``"closed_form"``
    The LP's solution as an interval end, ``a = max_omega (1 - B^{1/i})/(2(1 - cos omega))``.

In both methods the general FIR is found by bisection on its cutoff over
feasibility LPs (it has no closed form).

Options
-------
``evaluate`` (bool) -- run the simulations (``synthesize(..., evaluate=False)`` skips them).
``fir`` (bool, default True) -- also design the general FIR (``fir=False`` skips its
bisection; ``design.fir`` then holds ``taps = None`` and ``status = "skipped"``).
"""

from __future__ import annotations

import numpy as np

from ...result import Design
from .core import certificate as _certificate
from .core import design_values, setup
from .evaluate import evaluate as _evaluate
from .plot import plot
from .spec import MRCSpec, parse_spec

TASK = "mrc_lowpass"
METHODS = ("cvxpy", "closed_form")

__all__ = ["TASK", "METHODS", "MRCSpec", "parse_spec", "design", "certify", "plot",
           "export_tables"]


def design(problem, *, method: str = "cvxpy", solver: str = "CLARABEL", solver_options=None,
           evaluate: bool = True, fir: bool = True, **options) -> Design:
    """Design the MRC low-pass filter of ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : synth.problem.Problem
        A loaded ``mrc_lowpass`` problem.
    method : {"cvxpy", "closed_form"}
    solver : str
    solver_options : dict, optional
    evaluate : bool
        Also simulate PI / CRC / MRC (needs an ``[evaluation]`` section).
    fir : bool
        Also design the general zero-phase FIR (beyond the seed).

    Returns
    -------
    Design
        ``values`` holds ``a, b, i, cutoff_hz, per_order, fir``; ``evaluation`` holds
        ``tracking`` and ``recovery_periods``.

    Raises
    ------
    TypeError
        Unknown options.
    synth.ProblemError
        Unstable PI baseline loop.
    """
    if options:
        raise TypeError(f"mrc_lowpass design: unexpected option(s) {', '.join(sorted(options))}")
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    st = setup(problem.spec)
    values, status, seconds = design_values(st, method=method, solver=solver,
                                            solver_options=solver_options, fir=bool(fir))
    cert = _certificate(st, values)
    evaluation, artifacts = ({}, {})
    if evaluate and values.get("a") is not None:
        evaluation, artifacts = _evaluate(st, values)
    artifacts["setup"] = st
    msg = {"infeasible": "no exponent i in 1..i_max satisfies the bounds of eq. (21)",
           "unbounded": "the bounds never force |q| down to cutoff_gain: no finite cutoff "
                        "(tighten lambda)"}.get(status, "")
    return Design(task=TASK, method=method, solver=solver if method == "cvxpy" else None,
                  status=status, objective=values.get("cutoff_hz"), solve_seconds=seconds,
                  values=values, certificate=cert, problem=problem, evaluation=evaluation,
                  message=msg, artifacts=artifacts)


def certify(problem, values: dict):
    """Re-evaluate the certificate of stored design ``values`` (``synth check``)."""
    return _certificate(setup(problem.spec), values)


def export_tables(design_dict: dict):
    """Coefficient tables: ``q_taps`` (causal ``z^-n_q q``), ``fir_taps``, ``p_zpet_b/a``."""
    v = design_dict["design"]
    fs = design_dict["problem"]["raw"]["plant"]["fs_hz"]
    tables = {}
    if v.get("q_taps") is not None:
        tables["q_taps"] = np.asarray(v["q_taps"], dtype=float)
    if (v.get("fir") or {}).get("taps") is not None:
        tables["fir_taps"] = np.asarray(v["fir"]["taps"], dtype=float)
    tables["p_zpet_b"] = np.asarray(v["p_zpet"]["b"], dtype=float)
    tables["p_zpet_a"] = np.asarray(v["p_zpet"]["a"], dtype=float)
    meta = {"fs_hz": fs, "m": v["m"], "n_q": v.get("n_q"), "beta": v["beta"],
            "fir_delay": (v.get("fir") or {}).get("half_length"),
            "note": "Q(z) = (1-beta) z^-(N-m-n_q) q_taps(z) / (1 - beta z^-N) (seed 001 eq. 11)"}
    return tables, meta
