"""The certificate of a composition: the small-gain condition of the combined loop.

The small-gain function ``rho = |h - N_f Gamma|`` of a plug-in loop is the harness's
:func:`synth.harness.small_gain` (its module docstring derives it; Li et al. [1]_ eq. 21
and C.-X. Li et al. (2015) [2]_ eq. 12 are special cases).  Where F(z,d) multiplies both ``h``
and ``N_f`` (or ``N_f`` alone with ``h = 0``), ``rho = |F(e^{j omega}, d)| g(omega)`` with ``g``
independent of ``d`` and of the period (:func:`f_independent_factor`), which gives the
check over every ``d`` in ``[0, 1]``.

:func:`certificate` is the task's certificate hook
(:meth:`synth.tasks.contract.Task.certificate`): :func:`checks` of every complete scheme at
every scan frequency, after the baseline's.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...certify.continuum_fd import fd_continuum_check
from ...certify.grid import check_from_values, merge_members, refine_count
from ...certify.measured_checks import check_from_worst, small_gain_on_data, worst_over_chunks
from ...certify.slope_bounds import bounded_continuum_check, small_gain_enclosure
from ...harness import small_gain
from ...result import Certificate, Check
from .fractional import d_grid, vfd_response
from .loops import compositions, unit_f_loop

__all__ = ["certificate", "LoopFactor", "f_independent_factor", "checks",
           "continuum_small_gain", "design_grid_points", "measured_checks", "ALL_D_TEMPORARIES"]

#: Complex arrays of ``F(e^jw, d)`` on a chunk of measured points alive at once.
ALL_D_TEMPORARIES = 4


class LoopFactor:
    """``g(omega) = small_gain(loop, omega)`` as the ``factors`` of
    :func:`synth.certify.continuum_fd.fd_continuum_check`: its values and, on every interval of
    a grid, a bound of ``g`` and of its slope (:func:`synth.certify.slope_bounds.
    small_gain_enclosure`)."""

    def __init__(self, loop):
        self.loop = loop

    def values(self, omega) -> np.ndarray:
        """``g`` on ``omega``.

        Parameters
        ----------
        omega : ndarray
            Frequencies (rad/sample).
        """
        return small_gain(self.loop, omega)

    def bounds(self, omega):
        """``(sup, slope)``: bounds of ``g`` and of its slope on every interval.

        Parameters
        ----------
        omega : ndarray
            The grid (rad/sample).
        """
        e = small_gain_enclosure(self.loop, omega)
        return e.sup(), e.slope


def _sampled_if_unproven(c: Check) -> Check:
    """A continuum check whose between-points bound reaches the limit while its refined value
    does not stays sampled (``proven = None``) and says so; a value at the limit fails."""
    if c.proven is not False or not (np.isfinite(c.value) and c.value < c.bound):
        return c
    top = (np.inf if c.bound_between_points is None or c.grid_value is None
           else c.grid_value + c.bound_between_points)
    return dataclasses.replace(c, proven=None, description=(
        f"{c.description}; sampled only: not proven over the continuum (grid maximum "
        f"{c.grid_value:.6g} + the bound between points, after splitting, = {top:.6g} reaches "
        f"{c.bound:g}; the slope bounds of the loop's factors are too loose there)"))


def continuum_small_gain(name: str, loop, omega, fs_hz: float, description: str) -> Check:
    """``rho = |h - N_f Gamma| < 1`` of ``loop`` over the whole band: the grid maximum (the
    sampled check's value, ``grid_value``), refined, and the between-points bound of
    :func:`synth.certify.slope_bounds.small_gain_enclosure` with interval splitting
    (:func:`synth.certify.slope_bounds.bounded_continuum_check`).

    Parameters
    ----------
    name : str
        The check's name.
    loop : synth.harness.PluginLoop
    omega : ndarray
        The verification grid on ``[0, pi]`` (rad/sample).
    fs_hz : float
        Sampling rate (Hz).
    description : str
        The check's description (``"; over the whole band"`` appended).
    """
    c = bounded_continuum_check(
        name, lambda om: small_gain(loop, om),
        lambda om: small_gain_enclosure(loop, om).sup(), bound=1.0, omega=omega, fs_hz=fs_hz,
        description=description + "; over the whole band")
    return _sampled_if_unproven(c)


def f_independent_factor(baseline, scheme, learning):
    """``g(omega)``: the small-gain function of the loop with F(z,d) replaced by 1.

    Parameters
    ----------
    baseline : synth.harness.PluginLoop
        The PI loop.
    scheme : SchemeSpec
    learning : Learning
        Its learning filter.
    """
    loop = unit_f_loop(baseline, scheme, learning)
    return lambda omega: small_gain(loop, omega)


def design_grid_points(certificate: dict, scheme, learning=None) -> int:
    """The densest design grid behind the scheme (points on ``[0, pi]``; a learning filter
    fitted to a measurement counts its measured points).

    Parameters
    ----------
    certificate : dict
        The problem's ``[certificate]`` table.
    scheme : SchemeSpec
    learning : Learning, optional
        Its learning filter (for the measured points of a fit to a measurement).
    """
    n = [certificate["grid_points"]]
    if scheme.learning["kind"] == "fir_inverse":
        n.append(scheme.learning["frequency_samples"])
        if learning is not None and scheme.learning.get("data") == "measurement":
            n.append(int(learning.info["etfe_points"]))
    if scheme.vfd is not None:
        n.append(scheme.vfd.filter.s_omega + 1)
    return max(n)


def _hz(omega, fs):
    return np.asarray(omega) * fs / (2 * np.pi)


def _note(m, n: int) -> str:
    lo, hi = m.band_hz
    disc = ("worst case over each point's uncertainty disc" if m.radius is not None
            else "no uncertainty radii given: the measured values taken as exact")
    return (f"; loop closed on the measured response {m.source} at its {n} measured "
            f"frequencies in {lo:g}..{hi:g} Hz (0 Hz dropped: the PI integrator's pole), "
            f"{disc}; largest gap {m.largest_gap_hz:g} Hz, nothing claimed between the "
            "measured points or outside the band")


def measured_checks(comp, m, model_checks: list[Check]) -> list[Check]:
    """The ``<check>_measured`` twins of a composition's small-gain checks on ``m``.

    :func:`synth.certify.measured_checks.small_gain_on_data` of the combined loop (and of its
    F = 1 loop for the check over every ``d``: ``rho = |F| g`` for every plant in the disc,
    so its worst case is ``|F|`` times ``g``'s) at the measured frequencies, 0 Hz dropped;
    the points x ``d`` one reduced a chunk of frequencies at a time
    (:func:`synth.certify.measured_checks.worst_over_chunks`).

    Parameters
    ----------
    comp : Composition
    m : MeasuredResponse
        The stage's measurement.
    model_checks : list of Check
        The composition's checks on the model (their descriptions are reused).
    """
    baseline = comp.parts["baseline"]
    fs = baseline.fs_hz
    keep = m.frequency_hz > 0
    w, g_hat = m.omega[keep], m.H[keep]
    r = None if m.radius is None else m.radius[keep]
    where = {"measured_band_lo_hz": m.band_hz[0], "measured_band_hi_hz": m.band_hz[1],
             "measured_largest_gap_hz": m.largest_gap_hz}
    note = _note(m, int(w.size))
    desc = {c.name: c.description for c in model_checks}
    tag = f"{comp.scheme.name}@{comp.scan_hz:g}Hz"
    rho = small_gain_on_data(comp.loop, w, g_hat, r).worst
    out = [check_from_values(f"small_gain[{tag}]_measured", rho, bound=1.0,
                             frequency_hz=_hz(w, fs),
                             description=desc[f"small_gain[{tag}]"] + note)]
    if comp.G is not None:
        v = comp.scheme.vfd.filter
        g = small_gain_on_data(unit_f_loop(baseline, comp.scheme, comp.learning), w, g_hat,
                               r).worst
        dv = d_grid(v.s_d, 4)
        worst = worst_over_chunks(  # points x d, a chunk of frequencies at a time
            lambda s: np.abs(vfd_response(comp.G, v.n1, w[s], dv)) * g[s, None], w.size,
            row_bytes=16 * ALL_D_TEMPORARIES * dv.size)
        out.append(check_from_worst(
            f"small_gain_all_d[{tag}]_measured", worst, bound=1.0,
            frequency_hz=_hz(w, fs), other_axes={"d": dv},
            description=desc[f"small_gain_all_d[{tag}]"] + note))
    return [dataclasses.replace(c, where={**c.where, **where}) for c in out]


def checks(certificate: dict, comp, *, measured=None) -> list[Check]:
    """Certificate checks of one composition (one scheme at one scan frequency).

    ``certificate`` is the problem's ``[certificate]`` table (``grid_points``,
    ``pole_check_max_states``); ``measured`` the stage's measurement, or a sequence of them
    (a family: each ``_measured`` check the worst member's,
    :func:`synth.certify.grid.merge_members`); their checks follow the model's
    (:func:`measured_checks`).

    Parameters
    ----------
    certificate : dict
        The problem's ``[certificate]`` table.
    comp : Composition
    measured : MeasuredResponse or sequence of them, optional
        The stage's measurement(s).
    """
    baseline = comp.parts["baseline"]
    fs = baseline.fs_hz
    sch = comp.scheme
    tag = f"{sch.name}@{comp.scan_hz:g}Hz"
    omega = np.linspace(0.0, np.pi, refine_count(design_grid_points(certificate, sch,
                                                                  comp.learning)))
    out = [continuum_small_gain(
        f"small_gain[{tag}]", comp.loop, omega, fs,
        f"|h - N_f Gamma| < 1 (combined loop; seed 000 eq. 21, seed 001 eq. 12) "
        f"at N = {comp.period:.4f}, d = {comp.d:.4f}")]
    if comp.G is not None:
        v = sch.vfd.filter
        out.append(_sampled_if_unproven(fd_continuum_check(
            f"small_gain_all_d[{tag}]", comp.G, v.n1, bound=1.0, omega=omega,
            d=d_grid(v.s_d, 4), fs_hz=fs,
            factors=LoopFactor(unit_f_loop(baseline, sch, comp.learning)),
            description="|F(e^jw, d)| g(w) < 1 for every d in [0, 1] (4x S_d) -- valid for "
                        "every period with this F (seed 000 Theorem 1); over the whole band "
                        "and every d")))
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
    members = (() if measured is None else tuple(measured) if isinstance(measured, list | tuple)
               else (measured,))
    if members:
        out += merge_members([measured_checks(comp, m, out) for m in members],
                             [m.source for m in members])
    return out


def _small(comp, limit: int) -> bool:
    est = comp.loop.plant.A.shape[0] + comp.loop.controller.A.shape[0]
    for ch in (comp.loop.rc, comp.loop.rc_input, comp.loop.rc_feedback or ()):
        est += sum(s.delay + s.b.size + s.a.size for s in ch)
    return est <= limit


def certificate(st, values: dict) -> Certificate:
    """The baseline check and every complete scheme's checks at every scan frequency (with
    their ``_measured`` twins on the stage's measurements, :func:`checks`; for a family each
    twin is the worst member's, naming it, every member's margin listed).

    ``st`` is the task's :class:`~.setup.Setup`, ``values`` the designed values (plain JSON
    types when read back: the compositions are rebuilt by :func:`.loops.compositions`).

    Parameters
    ----------
    st : Setup
    values : dict
        The designed values.
    """
    cs = [st.baseline_check]
    for per in compositions(st, values).values():
        for c in per.values():
            cs += checks(st.spec.certificate, c, measured=st.members)
    return Certificate(tuple(cs))
