"""The certificate of a composition: the small-gain condition of the combined loop.

The small-gain function ``rho = |h - N_f Gamma|`` of a plug-in loop is the harness's
:func:`synth.harness.small_gain` (its module docstring derives it; seed 000 eq. 21 and
seed 001 eq. 12 are special cases).  Where F(z,d) multiplies both ``h`` and ``N_f`` (or
``N_f`` alone with ``h = 0``), ``rho = |F(e^{j omega}, d)| g(omega)`` with ``g``
independent of ``d`` and of the period (:func:`f_independent_factor`), which gives the
check over every ``d`` in ``[0, 1]``.
"""

from __future__ import annotations

import numpy as np

from ...harness import small_gain
from ...harness.certify import check_from_values, refine_count
from ...result import Check
from .fractional import d_grid, vfd_response
from .loops import unit_f_loop

__all__ = ["f_independent_factor", "checks", "design_grid_points"]


def f_independent_factor(baseline, scheme, learning):
    """``g(omega)``: the small-gain function of the loop with F(z,d) replaced by 1."""
    loop = unit_f_loop(baseline, scheme, learning)
    return lambda omega: small_gain(loop, omega)


def design_grid_points(certificate: dict, scheme) -> int:
    """The densest design grid behind the scheme (points on ``[0, pi]``)."""
    n = [certificate["grid_points"]]
    if scheme.learning["kind"] == "fir_inverse":
        n.append(scheme.learning["frequency_samples"])
    if scheme.vfd is not None:
        n.append(scheme.vfd.filter.s_omega + 1)
    return max(n)


def _hz(omega, fs):
    return np.asarray(omega) * fs / (2 * np.pi)


def checks(certificate: dict, comp) -> list[Check]:
    """Certificate checks of one composition (one scheme at one scan frequency).

    ``certificate`` is the problem's ``[certificate]`` table (``grid_points``,
    ``pole_check_max_states``).
    """
    baseline = comp.parts["baseline"]
    fs = baseline.fs_hz
    sch = comp.scheme
    tag = f"{sch.name}@{comp.scan_hz:g}Hz"
    omega = np.linspace(0.0, np.pi, refine_count(design_grid_points(certificate, sch)))
    rho = small_gain(comp.loop, omega)
    out = [check_from_values(
        f"small_gain[{tag}]", rho, bound=1.0, frequency_hz=_hz(omega, fs),
        description=f"|h - N_f Gamma| < 1 (combined loop; seed 000 eq. 21, seed 001 eq. 12) "
                    f"at N = {comp.period:.4f}, d = {comp.d:.4f}")]
    if comp.G is not None:
        v = sch.vfd.filter
        g = f_independent_factor(baseline, sch, comp.learning)(omega)
        dv = d_grid(v.s_d, 4)
        f = np.abs(vfd_response(comp.G, v.n1, omega, dv))
        out.append(check_from_values(
            f"small_gain_all_d[{tag}]", f * g[:, None], bound=1.0,
            frequency_hz=_hz(omega, fs), other_axes={"d": dv},
            description="|F(e^jw, d)| g(w) < 1 for every d in [0, 1] (4x S_d) -- valid for "
                        "every period with this F (seed 000 Theorem 1)"))
    if _small(comp, certificate["pole_check_max_states"]):
        ss = comp.loop.state_space()
        poles = ss.poles()
        bad = comp.loop.unstable_modes()
        inside = np.abs(poles)[np.abs(poles) < 1 - 1e-9]
        val = float(np.max(np.abs(bad))) if bad.size else float(np.max(inside, initial=0.0))
        out.append(Check(name=f"closed_loop_poles[{tag}]", value=val, bound=1.0,
                         worst_frequency_hz=None, grid_points=int(poles.size),
                         where={"states": int(ss.A.shape[0])},
                         description="largest modulus of the full LTI loop's poles (hidden "
                                     "modes excluded; PluginLoop.is_stable(include_rc=True))"))
    return out


def _small(comp, limit: int) -> bool:
    est = comp.loop.plant.A.shape[0] + comp.loop.controller.A.shape[0]
    for ch in (comp.loop.rc, comp.loop.rc_input, comp.loop.rc_feedback or ()):
        est += sum(s.delay + s.b.size + s.a.size for s in ch)
    return est <= limit
