"""The small-gain condition of the combined loop, from :class:`PluginLoop`'s responses.

Let the RC chain be ``L = N_f / (1 - h)``: ``N_f`` the product of its filter stages and ``h``
the open response of its (single) loop stage (``h = 0`` without one).  With the baseline
responses of the harness (``Y_w, U_w = T0, U0`` for reference injection, ``Pd, Su`` for
plant-input injection) and the input/feedback chains ``E``, ``M``, the signal entering the
RC path when ``u_rc`` is injected is ``x = -Gamma u_rc`` with

.. math::  \\Gamma = E\\,Y_w - M\\,U_w ,

so the return difference is ``1 + L Gamma = (1 - h + N_f Gamma) / (1 - h)``.  ``N_f``, ``h``
and ``Gamma`` are stable, so by the small-gain theorem the loop is stable if

.. math::  \\rho(\\omega) = |h(e^{j\\omega}) - N_f(e^{j\\omega}) \\Gamma(e^{j\\omega})| < 1
           \\quad \\forall \\omega .

Special cases: seed 000 (reference injection, ``h = F z^-N~``, ``N_f = k_c z^m C_i h``,
``Gamma = T``): ``rho = |F z^-N~ (1 - k_c z^m C_i T)|``, eq. (21); seed 001 CRC
(plant-input, ``h = 0``, ``N_f = z^-(N-m) q``, ``Gamma = (P P_ZPET - z^-m)/(1 + P C)``):
``rho = |q| |P P_ZPET - z^-m| / |1 + P C|``, eq. (12); seed 001 MRC:
``rho = |beta - (1 - beta) z^m q Gamma|``.  Where F(z,d) multiplies both ``h`` and
``N_f`` (or ``N_f`` alone with ``h = 0``), ``rho = |F(e^{j omega}, d)| g(omega)`` with ``g``
independent of ``d`` and of the period, which gives the check over every ``d`` in
``[0, 1]``.
"""

from __future__ import annotations

import numpy as np

from ...harness import PluginLoop, chain_response
from ...harness.certify import check_from_values, refine_count
from ...result import Check
from .fractional import d_grid, vfd_response

__all__ = ["small_gain", "f_independent_factor", "checks", "design_grid_points"]


def small_gain(loop: PluginLoop, omega) -> np.ndarray:
    """``rho(omega) = |h - N_f Gamma|`` of the combined loop (see the module docstring).

    Examples
    --------
    Seed 000's RC ``z^-N/(1 - z^-N)`` with ``q = 1`` and no learning filter on a toy loop:
    ``rho = |z^-N (1 - T)| = |1 - T|``.

    >>> from synth.harness import Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=10), Stage.loop(delay=10)], fs_hz=50e3)
    >>> w = np.array([0.1, 1.0])
    >>> bool(np.allclose(small_gain(loop, w), np.abs(1 - loop.baseline_complementary(w))))
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    loops = [s for s in loop.rc if s.kind == "loop"]
    if len(loops) > 1:
        raise ValueError(f"small_gain: expected at most one loop stage in the RC chain, got "
                         f"{len(loops)}")
    b = loop.baseline_responses(omega)
    yw, uw = (b["T0"], b["U0"]) if loop.inject == "reference" else (b["Pd"], b["Su"])
    e = chain_response(loop.rc_input, omega)
    m = (np.zeros(omega.shape, complex) if loop.rc_feedback is None
         else chain_response(loop.rc_feedback, omega))
    gamma = e * yw - m * uw
    nf = chain_response([s for s in loop.rc if s.kind == "filter"], omega)
    h = 1.0 - loops[0].inverse_response(omega) if loops else np.zeros(omega.shape, complex)
    return np.abs(h - nf * gamma)


def f_independent_factor(spec, scheme, learning):
    """``g(omega)``: the small-gain function of the loop with F(z,d) replaced by 1."""
    from .components import unit_f_loop

    loop = unit_f_loop(spec, scheme, learning)
    return lambda omega: small_gain(loop, omega)


def design_grid_points(spec, scheme) -> int:
    """The densest design grid behind the scheme (points on ``[0, pi]``)."""
    n = [spec.certificate["grid_points"]]
    if scheme.learning["kind"] == "fir_inverse":
        n.append(scheme.learning["frequency_samples"])
    if scheme.vfd is not None:
        n.append(scheme.vfd.s_omega + 1)
    return max(n)


def _hz(omega, fs):
    return np.asarray(omega) * fs / (2 * np.pi)


def checks(spec, comp) -> list[Check]:
    """Certificate checks of one composition (one scheme at one scan frequency)."""
    fs = spec.fs_hz
    sch = comp.scheme
    tag = f"{sch.name}@{comp.scan_hz:g}Hz"
    omega = np.linspace(0.0, np.pi, refine_count(design_grid_points(spec, sch)))
    rho = small_gain(comp.loop, omega)
    out = [check_from_values(
        f"small_gain[{tag}]", rho, bound=1.0, frequency_hz=_hz(omega, fs),
        description=f"|h - N_f Gamma| < 1 (combined loop; seed 000 eq. 21, seed 001 eq. 12) "
                    f"at N = {comp.period:.4f}, d = {comp.d:.4f}")]
    if comp.G is not None:
        v = sch.vfd
        g = f_independent_factor(spec, sch, comp.learning)(omega)
        dv = d_grid(v.s_d, 4)
        f = np.abs(vfd_response(comp.G, v.n1, omega, dv))
        out.append(check_from_values(
            f"small_gain_all_d[{tag}]", f * g[:, None], bound=1.0,
            frequency_hz=_hz(omega, fs), other_axes={"d": dv},
            description="|F(e^jw, d)| g(w) < 1 for every d in [0, 1] (4x S_d) -- valid for "
                        "every period with this F (seed 000 Theorem 1)"))
    n_states = comp.loop.state_space().A.shape[0] if _small(comp, spec) else None
    if n_states is not None:
        ss = comp.loop.state_space()
        poles = ss.poles()
        bad = comp.loop.unstable_modes()
        inside = np.abs(poles)[np.abs(poles) < 1 - 1e-9]
        val = float(np.max(np.abs(bad))) if bad.size else float(np.max(inside, initial=0.0))
        out.append(Check(name=f"closed_loop_poles[{tag}]", value=val, bound=1.0,
                         worst_frequency_hz=None, grid_points=int(poles.size),
                         where={"states": int(n_states)},
                         description="largest modulus of the full LTI loop's poles (hidden "
                                     "modes excluded; PluginLoop.is_stable(include_rc=True))"))
    return out


def _small(comp, spec) -> bool:
    lim = spec.certificate["pole_check_max_states"]
    est = comp.loop.plant.A.shape[0] + comp.loop.controller.A.shape[0]
    for ch in (comp.loop.rc, comp.loop.rc_input, comp.loop.rc_feedback or ()):
        est += sum(s.delay + s.b.size + s.a.size for s in ch)
    return est <= lim
