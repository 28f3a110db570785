"""The certificate of a ``continuous_rc`` design: eq. (10), (14), (21) and the law's poles.

On the model the frequency checks are proven over every ``omega >= 0``
(:func:`synth.certify.continuum_s.imaginary_axis_check` on the rational forms of
:mod:`.rational`); on a measurement the same checks are made on the measured points
(:func:`.measured.measured_checks`).
"""

from __future__ import annotations

import numpy as np

from ...certify.continuum_s import imaginary_axis_check
from ...certify.grid import merge_members
from ...lti import ContinuousTF, butterworth
from ...result import Certificate, Check
from .damping import closed_loop_poles
from .grids import rc_grid
from .measured import measured_checks
from .rational import eq10_term, eq14_terms, eq21_terms, loop_polynomials
from .rcfit import r_tf
from .setup import Setup

__all__ = ["certificate"]


def certificate(setup: Setup, values: dict) -> Certificate:
    """Checks of eq. (10), (14) and (21) on a log grid 8x denser than the design grid.

    Also the closed-loop stability of ``T-bar`` (the constraint of eq. 20) as
    ``damping_stability``: largest real part of its poles (rad/s), bound 0.  Everything
    designed is read from ``values`` (plain JSON types are fine); without a ``k_T`` (a
    failed fit) only the checks of the law are made.

    When the plant was measured, the same checks on the measured points follow, named
    ``<check>_measured`` (:func:`~.measured.measured_checks`), with
    ``damping_nyquist_measured`` in place of the pole check; a plant that is only measured
    has only those.

    Parameters
    ----------
    setup : Setup
        The problem's grids and measurements.
    values : dict
        The designed values.
    """
    spec = setup.spec
    checks = _model_checks(setup, values) if setup.has_model else []
    members = setup.members or (() if setup.measurement is None else (setup.measurement,))
    if members:   # one measurement: its checks; a family: the worst member's, all listed
        checks += merge_members([measured_checks(spec, values, m) for m in members],
                                [m.source for m in members])
    return Certificate(tuple(checks))


class _Proof:
    """What every check on the model shares: the verification grid, the law's loop
    polynomials, ``w_G``, ``Q`` and the responses of :func:`~.grids.rc_grid` there."""

    def __init__(self, setup: Setup, values: dict):
        spec = self.spec = setup.spec
        self.w = setup.verification_omega_rad_s
        self.ki, self.wc = float(values["k_i"]), float(values["omega_c_rad_s"])
        self.wq = float(values["omega_Q_rad_s"])
        self.grid = rc_grid(spec, self.ki, self.wc, self.w, self.wq)
        self.loop = loop_polynomials(spec, self.ki, self.wc)
        self.w_g = spec.uncertainty.transfer_function()
        self.q = butterworth(spec.q_order, self.wq)

    def check(self, name, terms, sampled, description) -> Check:
        """``name`` proven over every ``omega >= 0``, bound 1, sampled on the grid."""
        return imaginary_axis_check(name, terms, bound=1.0, omega_rad_s=self.w, values=sampled,
                                    description=description)


def _model_checks(setup: Setup, values: dict) -> list[Check]:
    """The checks on the model (all of them when the plant was not measured).

    The frequency checks are proven over every ``omega >= 0``
    (:func:`synth.certify.continuum_s.imaginary_axis_check` on the rational forms of
    :mod:`.rational`): ``grid_value`` is the sampled check on the verification grid,
    ``value`` the refined worst value, ``bound_between_points`` the rise bound.
    """
    p = _Proof(setup, values)
    spec, grid = p.spec, p.grid
    poles = closed_loop_poles(spec.plant, spec.law, spec.kp, p.ki, spec.filter_order, p.wc)
    checks = [
        Check("damping_stability", float(np.max(poles.real)), 0.0, None, int(poles.size),
              "max Re(lambda) of the closed loop T-bar < 0 (seed 003 eq. 20 constraint), rad/s"),
        p.check("damping_robust_stability", eq21_terms(p.loop, p.w_g),
                np.abs(grid.w_G * grid.T), "|w_G T-bar| < 1 (seed 003 eq. 21)"),
    ]
    if values.get("k_T") is not None:
        checks += _rc_checks(p, values)
    return checks + _rich_checks(p, values)


def _rc_checks(p: _Proof, values: dict) -> list[Check]:
    """Eq. (10) and (14) of the Butterworth design's ``R = W_T^-1 Q``."""
    r_sys = r_tf(float(values["k_T"]), float(values["omega_T_rad_s"]), p.spec.q_order, p.wq)
    a, b = p.grid.terms(r_sys.frequency_response(p.w))
    return [
        p.check("rc_stability", [eq10_term(p.loop, p.q, r_sys)], a,
                "|Q - T-bar R| < 1 (seed 003 eq. 10)"),
        p.check("rc_robust_stability", eq14_terms(p.loop, p.q, r_sys, p.w_g), a + b,
                "|Q - T-bar R| + |T-bar w_T R| < 1 (seed 003 eq. 14, w_T = |S-bar w_G| by "
                "eq. 16)"),
    ]


def _rich_checks(p: _Proof, values: dict) -> list[Check]:
    """Eq. (14) for the richer ``R(s)``, at the design's ``omega_Q`` and the widest one
    that keeps ``J_T*`` (when designed)."""
    spec, checks = p.spec, []
    rich = values.get("rich_R")
    if rich:
        rr = ContinuousTF(rich["num"], rich["den"])
        a, b = p.grid.terms(rr.frequency_response(p.w))
        checks.append(p.check(
            "rich_rc_robust_stability", eq14_terms(p.loop, p.q, rr, p.w_g), a + b,
            "eq. (14) for the richer R(s) (free numerator over the poles of Q)"))
    wide = values.get("rich_wider_q")
    if wide and wide.get("rich_R"):
        wq2 = 2 * np.pi * float(wide["q_cutoff_hz"])
        g2 = rc_grid(spec, p.ki, p.wc, p.w, wq2)
        rich = ContinuousTF(wide["rich_R"]["num"], wide["rich_R"]["den"])
        a, b = g2.terms(rich.frequency_response(p.w))
        checks.append(p.check(
            "rich_wide_q_rc_robust_stability",
            eq14_terms(p.loop, butterworth(spec.q_order, wq2), rich, p.w_g), a + b,
            f"eq. (14) for the richer R(s) with omega_Q = 2 pi "
            f"{float(wide['q_cutoff_hz']):g} rad/s"))
    return checks
