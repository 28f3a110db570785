"""The design of a ``compose`` problem: every scheme's learning filter and F(z,d).

:func:`design` is the task's design hook (:meth:`synth.tasks.contract.Task.design`): per
scheme it identifies the learning filter (:func:`.components.learning_filter`; schemes of
the same injection and learning table share one), designs F(z,d) where the delay is
``vfd`` (:func:`.components.delay_design`) and assembles the loop at every scan frequency
(:func:`.loops.compose`).  A scheme whose solve fails keeps ``None`` for that part; the
message names the scheme and what to relax.
"""

from __future__ import annotations

import numpy as np

from ...errors import ProblemError
from ...result import STATUSES
from ..contract import Solution
from .components import delay_design, learning_filter
from .loops import compose
from .setup import Setup
from .spec import SchemeSpec

__all__ = ["design"]


def _worst(statuses) -> str:
    return max(statuses, key=STATUSES.index, default="optimal")


def _failure(sch: SchemeSpec, part: str, status: str) -> str:
    """The message of a non-optimal solve: the scheme, the part, what to relax."""
    what = ("the FIR fit of its learning filter" if part == "learning"
            else "the combined F(z,d) design")
    if status == "optimal_inaccurate":
        return (f"scheme {sch.name!r}: {what} is optimal_inaccurate; tighten the solver "
                "tolerances or try another solver")
    if part == "learning":
        return (f"scheme {sch.name!r}: {what} is {status}; relax {sch.key}.learning (fewer "
                "taps, another delay) or try another solver")
    return (f"scheme {sch.name!r}: {what} is {status}: no filter of length "
            f"{sch.vfd.filter.length} meets small_gain_bound = {sch.vfd.small_gain_bound:g}; "
            f"relax {sch.key}.delay.small_gain_bound (toward 1), lengthen the filter or lower "
            f"{sch.key}.internal_model.kc")


def _scheme_values(sch, learning, G, vrec, status, per) -> dict:
    """The JSON values of one scheme (``None`` for the parts whose solve failed)."""
    first = next(iter(per.values())) if per else None
    return {"name": sch.name, "inject": sch.inject, "periods": sch.periods,
            "internal_model": dict(sch.internal_model), "delay": dict(sch.delay),
            "lowpass": dict(sch.lowpass), "status": status,
            "learning": None if learning is None else learning.to_values(),
            "G": None if G is None else np.asarray(G).tolist(),
            "n1": None if sch.vfd is None else sch.vfd.filter.n1,
            "vfd_design": vrec,
            "filter_lengths": None if first is None else {
                "learning": int(sum(s.b.size for s in first.learning.stages)),
                "delay_lowpass": int(first.h.b.size)},
            "per_scan": None if per is None else [
                {"scan_hz": c.scan_hz, "N": c.period, "n_int": c.n_int, "d": c.d,
                 "h_taps": c.h.b.tolist(), "h_den": c.h.a.tolist(), "h_advance": c.h.advance}
                for c in per.values()]}


def _check_method(spec, method: str) -> None:
    """A combined F(z,d) has no closed form: a ProblemError naming its key."""
    if method != "closed_form":
        return
    for sch in spec.schemes:
        if sch.vfd is not None and sch.vfd.design == "combined":
            raise ProblemError("the combined F(z,d) design has no closed form; use "
                               "method='cvxpy'", key=f"{sch.key}.delay.design")


def design(st: Setup, *, method: str = "cvxpy", solver: str = "CLARABEL",
           solver_options=None) -> Solution:
    """Identify the learning filters and design every F(z,d) of ``st.spec``.

    Parameters
    ----------
    st : Setup
    method : {"cvxpy", "closed_form"}
        See :class:`~synth.tasks.compose.Compose`.
    solver : str
        The CVXPY solver.
    solver_options : dict or None
        Passed to :func:`synth.solve.solve`.

    Returns
    -------
    Solution
        ``values["schemes"]``: per scheme its components, ``status``, learning filter,
        ``G`` of F(z,d) and per-scan delays (``None`` where a solve failed); ``status`` the
        worst over the solves; ``objective`` the first F(z,d) objective.

    Raises
    ------
    synth.ProblemError
        A combined F(z,d) with ``method="closed_form"``; a period too short for a scheme.
    """
    spec = st.spec
    _check_method(spec, method)
    learned, statuses, messages, entries, comps = {}, [], [], [], {}
    for sch in spec.schemes:
        key = (sch.inject, tuple(sorted(sch.learning.items())))  # same experiment, same filter
        if key not in learned:
            learned[key] = learning_filter(st, sch, method=method, solver=solver,
                                           solver_options=solver_options)
        lf, status = learned[key]
        G, vrec, per = None, None, None
        if status != "optimal":
            messages.append(_failure(sch, "learning", status))
        if lf is not None and sch.vfd is not None:
            G, vrec = delay_design(st, sch, lf, solver=solver, solver_options=solver_options)
            status = _worst([status, vrec["status"]])
            if vrec["status"] != "optimal":
                messages.append(_failure(sch, "delay", vrec["status"]))
        if lf is not None and (sch.vfd is None or G is not None):
            per = comps[sch.name] = {scan: compose(st, sch, scan, learning=lf, G=G,
                                                   vfd_design=vrec) for scan in spec.scan_hz}
        statuses.append(status)
        entries.append(_scheme_values(sch, lf, G, vrec, status, per))
    values = {"fs_hz": spec.fs_hz, "baseline_pole_modulus": st.baseline_check.value,
              "schemes": entries}
    objs = [e["vfd_design"]["objective"] for e in entries
            if e["vfd_design"] and e["vfd_design"].get("objective") is not None]
    return Solution(values=values, status=_worst(statuses),
                    objective=objs[0] if objs else None, message="; ".join(messages),
                    artifacts={"compositions": comps})
