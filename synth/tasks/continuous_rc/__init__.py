"""Task ``continuous_rc``: low-order continuous-time robust plug-in RC (seed 003).

Eielsen, Gravdahl, Leang, "Low-order continuous-time robust repetitive control:
application in nanopositioning".  Steps:

1. the damping and tracking law (I or PI with two low-pass filters, eq. 17-19)
   tuned by ``min J_C = ||1 - |T-bar|||_2`` (eq. 20) -- exhaustive grid (Fig. 9)
   refined by Nelder-Mead (not convex: the same in every method);
2. ``Q`` (Butterworth, order ``n_r``, ``omega_Q``) and ``W_T`` (Butterworth,
   DC gain ``1/k_T``, cutoff ``omega_T``), ``R = W_T^-1 Q`` (eq. 11), minimising
   ``J_T`` (eq. 22) with ``w_T = |S-bar w_G|`` (eq. 16);
3. beyond the seed, a richer ``R(s)`` (free numerator over the poles of ``Q``);
4. the delay offset ``delta*`` (Sec. 4.2.2, Table 4);
5. the digital implementation at ``fs`` on the shared harness (Sec. 5, Table 5)
   and the BBD clock of the analog one (eq. 27).

Methods
-------
``"cvxpy"``
    Inner problem of step 2 (fixed ``omega_T``) as an SOCP epigraph (DPP, built
    once, Clarabel by default) through :func:`synth.solve.solve`; outer 1-D search.
``"closed_form"``
    The exhaustive ``(k_T, omega_T)`` grid of Fig. 11, refined by Brent.

Contract
--------
``setup(spec)`` (no options) gives the grids (:class:`~.core.CRCSetup`);
``design(setup, method=, solver=, solver_options=)`` runs steps 1-4 (message
"the J_T fit (eq. 22) found no solution" when step 2 fails); ``certificate(setup,
values)``; ``evaluate(setup, values)`` runs step 5 (needs ``[evaluation]``).

Certificate
-----------
``damping_stability``, ``damping_robust_stability`` (eq. 21), ``rc_stability``
(eq. 10), ``rc_robust_stability`` (eq. 14), and ``rich_rc_robust_stability``, on
a log grid 8x denser than the design grid, the frequency checks proven over every
``omega >= 0`` (:func:`synth.harness.continuum_s.imaginary_axis_check` on the rational
forms of :mod:`.rational`).

Measured stages
---------------
A ``[plant.measured]`` table adds the same checks on the measured points, named
``<check>_measured`` (worst over each uncertainty disc), and ``damping_nyquist_measured``
(the winding count that stands in for the pole check on data; not a proof between
points) -- :mod:`.measured`.  A plant given only by its measurement (``kind = "frd"``,
continuous) is designed on its measured points (J_C of eq. 20, the J_T fit of eq. 22)
and certified on them; the time simulation, which needs a model, runs on a rational fit
of the data made once in ``setup`` and reported as ``evaluation["model_fit"]``
(:func:`.core.simulation_model`).  A family of measurements beside the model (``files =
[...]``): J_C is the worst over the model and the members, the J_T fit has a constraint per
member and point (worst over each disc), and each ``_measured`` check is the worst member's
with every member's margin (:func:`synth.harness.certify.merge_members`).  A family known
only by its data (``[plant] kind = "frd"``, ``files = [...]``): the same without the model
-- J_C the worst over the members, the design grid and the simulation's model fit the
nominal member's (:func:`.datagrid.nominal_measurement`).
docs/tasks/continuous_rc.md, "From measurements" and "Families of measurements".
"""

from __future__ import annotations

import numpy as np

from ...lti import ContinuousTF
from .core import CRCSetup, certificate, design, setup
from .digital import tustin
from .evaluate import evaluate
from .inputs import sizes as sizes
from .inputs import validate as validate
from .plot import plot
from .spec import CRCSpec, parse_spec

TASK = "continuous_rc"
METHODS = ("cvxpy", "closed_form")
#: The task has no keyword options.
OPTIONS: dict[str, str] = {}

__all__ = ["TASK", "METHODS", "OPTIONS", "CRCSetup", "CRCSpec", "parse_spec", "setup",
           "design", "certificate", "evaluate", "plot", "export_tables", "rc_chains"]


def export_tables(design_dict: dict):
    """Coefficient tables of ``Q``, ``R``, ``W_T`` (continuous, descending powers of s)
    and the delay offsets; metadata names the law parameters."""
    v = design_dict["design"]
    tables = {}
    for name in ("Q", "R", "W_T"):
        if v.get(name):
            tables[f"{name}_num"] = np.asarray(v[name]["num"], dtype=float)
            tables[f"{name}_den"] = np.asarray(v[name]["den"], dtype=float)
    if v.get("rich_R"):
        tables["rich_R_num"] = np.asarray(v["rich_R"]["num"], dtype=float)
        tables["rich_R_den"] = np.asarray(v["rich_R"]["den"], dtype=float)
    tables["delta_s"] = np.array([[d["f_p_hz"], d["delta_s"]] for d in v["delta_s"]])
    ev = design_dict.get("evaluation") or {}
    if ev.get("fs_hz") and v.get("Q") and v.get("R"):
        # the DSP's filters: Tustin images at fs, powers of z^-1 (as the harness runs them)
        for name in ("Q", "R"):
            b, a = tustin(ContinuousTF(v[name]["num"], v[name]["den"]), ev["fs_hz"])
            tables[f"{name}d_b"], tables[f"{name}d_a"] = b, a
    meta = {"law": v["law"], "kp": v["kp"], "k_i": v["k_i"],
            "omega_c_rad_s": v["omega_c_rad_s"], "k_T": v["k_T"],
            "omega_T_rad_s": v["omega_T_rad_s"], "fs_hz": ev.get("fs_hz"),
            "note": "X_num/X_den: continuous-time filters in s (seed 003 eq. 11); Xd_b/Xd_a: "
                    "their Tustin images at fs_hz in powers of z^-1; delta_s rows: "
                    "[f_p_hz, delta_s] (Sec. 4.2.2); RC delay tau_p - delta"}
    notes = {"Q": "Q(s), Butterworth of order n_r (seed 003 eq. 11)",
             "R": "R(s) = W_T^-1 Q (seed 003 eq. 11)",
             "W_T": "W_T(s), Butterworth with DC gain 1/k_T (seed 003 eq. 11)",
             "rich_R": "richer R(s): free numerator over the poles of Q (beyond seed 003)"}
    meta["table_notes"] = {
        **{f"{k}_{p}": f"{v}, {'numerator' if p == 'num' else 'denominator'} in descending "
                       "powers of s" for k, v in notes.items() for p in ("num", "den")},
        "delta_s": "rows [f_p_hz, delta_s]: the delay offset delta* (seed 003 Sec. 4.2.2, "
                   "Table 4)",
        **{f"{k}d_{p}": f"Tustin image of {k}(s) at fs (seed 003 Sec. 5.2), powers of z^-1"
           for k in ("Q", "R") for p in ("b", "a")}}
    meta["table_notes"] = {k: v for k, v in meta["table_notes"].items() if k in tables}
    return tables, meta


def rc_chains(design_dict: dict, *, scan_hz: float | None = None, n: int | None = None):
    """The digital implementation's RC path at ``scan_hz`` (:class:`synth.rc_chain.RCChain`).

    The loop of :func:`.evaluate.scan_loop` (what the evaluation simulates, Sec. 5.2):
    ``v = e + z^-D (Q_d A_d) v``, ``u_rc = z^-D (R_d A_d) v`` with the Tustin images
    ``Q_d``, ``R_d`` and the Thiran all-pass ``A_d`` of the fractional delay, at the
    ``[evaluation]`` sampling rate and linear range.  The analog implementation's design
    (``implementation = "analog"``) is exported as this digital implementation too.

    Parameters
    ----------
    design_dict : dict
        ``Design.to_dict()`` (read back from JSON).
    scan_hz : float, optional
        Default: the first ``[evaluation] scan_hz``.
    n : int, optional
        Unused (no gain schedule).

    Returns
    -------
    dict
        ``{"RC": RCChain}``; empty when the design has no ``k_T`` (step 2 failed).
    """
    from ...problem import load_problem
    from ...rc_chain import RCChain
    from .digital import delay_split
    from .evaluate import scan_loop

    del n
    p = load_problem(design_dict["problem"]["raw"],
                     source=design_dict["problem"].get("source"))
    st = setup(p.spec)
    v, ev = design_dict["design"], st.spec.evaluation
    if v.get("k_T") is None:
        return {}
    if ev is None:
        raise ValueError("evaluation: the problem has no [evaluation] section (fs_hz of the "
                         "digital implementation)")
    scan = float(ev["scan_hz"][0] if scan_hz is None else scan_hz)
    loop, delta = scan_loop(st, v, scan, ev["linear_range_um"])
    big, frac = delay_split((1.0 / scan - delta) * ev["fs_hz"], ev["thiran_order"])
    return {"RC": RCChain(
        scheme="RC", loop=loop, scan_hz=scan, n_tilde=int(big), d=float(frac), m=None,
        notes={("rc", 0): "v = e + z^-D (Q_d A_d) v: Q_d the Tustin Q(s) (seed 003 eq. 5, 11), "
                          f"A_d a Thiran all-pass of order {ev['thiran_order']} for d",
               ("rc", 1): "u_rc = z^-D (R_d A_d) v: R_d the Tustin R(s) (seed 003 eq. 5, 11)"},
        equation=f"Gamma = R e^(-tau s)/(1 - Q e^(-tau s)), tau = 1/f_p - delta*, delta* = "
                 f"{delta:.6g} s (seed 003 eq. 5, Sec. 4.2.2, 5.2)")}
