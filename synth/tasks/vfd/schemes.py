"""The loop of seed 000 Fig. 1 and its four schemes (Table I) on the shared harness.

Baseline: PI ``C_f(z) = kp + ki Ts/(z - 1)`` around the plant of eq. (26); ``T = P C_f /
(1 + P C_f)``; ``C_i`` the ZPETC inverse of ``T`` (eq. 17-18, :func:`synth.zpetc.zpetc`) with
phase lead ``z^m`` so that ``z^m C_i T = B_u B_f / beta^2`` (eq. 22).  The RC output is added
to the reference of the closed loop (``C_i`` inverts the closed loop), and the RC path is

.. math::  L = k_c z^m C_i \\frac{F z^{-\\tilde N}}{1 - F z^{-\\tilde N}}, \\qquad
           S = \\frac{S_0 (1 - F z^{-\\tilde N})}{1 - F z^{-\\tilde N}(1 - k_c z^m C_i T)}

(eq. 19).  ``F`` has taps ``f_n``, ``n = n1..n2`` (non-causal for ``n1 < 0``), so with
``b(z^-1) = sum f_n z^-(n - n1)``: ``F z^-N = z^-(N + n1) b``.  As harness stages:

* ``Stage.loop(b, delay = N + n1)``: ``1/(1 - F z^-N)``;
* ``Stage.filter(b * C_i.b, C_i.a, delay = N + n1 - m, gain = kc)``: ``kc z^m C_i F z^-N``
  (the seed's "delay term ``z^{-N+m}``" absorbing the phase lead and ``F``'s non-causal taps).

Schemes: ``RC`` -- ``F = q(z)``, ``N = round(N)``; ``LIFRC`` -- ``F = L(z, d) q(z)`` (Lagrange
eq. 24-25, order M), ``N = floor(N) - 1``, ``d = N - floor(N) + 1 in [1, 2)``; ``FDFRC`` --
``F = F(z, d)``, ``N = floor(N)``, ``d = N - floor(N) in [0, 1)``; ``PI`` -- no RC.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...harness.measured_checks import MeasuredSmallGain, small_gain_on_data
from ...harness.plugin_loop import PluginLoop
from ...harness.stages import Stage
from ...lti import feedback, fir_response, pi_controller
from ...plant import design_model, measurements_of
from ...zpetc import ZPETC, zpetc
from ..contract import baseline_loop
from .spec import VFDSpec
from .wls import verification_grids, vfd_response, vfd_taps

__all__ = ["FRACTIONAL_SCHEMES", "LoopSetup", "MeasuredLoop", "SchemeFilter", "lagrange_taps",
           "scheme_filter", "rc_stages"]

FRACTIONAL_SCHEMES = ("PI", "RC", "LIFRC", "FDFRC")


def lagrange_taps(d, order: int = 3) -> np.ndarray:
    """``A_k = prod_{i != k} (d - i)/(k - i)``, ``k = 0..M``: ``L(z, d) = sum A_k z^-k`` (eq. 25).

    ``d`` a number gives shape ``(M + 1,)``; an array of delays gives one row of taps per
    delay, shape ``d.shape + (M + 1,)`` (the same arithmetic, element by element).

    Examples
    --------
    >>> (lagrange_taps(1.0) + 0.0).tolist()   # an integer delay is exact
    [0.0, 1.0, 0.0, 0.0]
    >>> float(lagrange_taps(1.5).sum())   # unity DC gain
    1.0
    >>> bool(np.array_equal(lagrange_taps(np.array([1.0, 1.5]))[1], lagrange_taps(1.5)))
    True
    """
    d = np.asarray(d, dtype=float)
    a = np.ones(d.shape + (order + 1,))
    for k in range(order + 1):
        for i in range(order + 1):
            if i != k:
                a[..., k] *= (d - i) / (k - i)
    return a


@dataclass(frozen=True)
class SchemeFilter:
    """The filter and delay of one scheme at one ``N = fs/f_d``.

    Attributes
    ----------
    scheme : str
    taps : ndarray
        ``f_n`` for ``n = n1 ..`` (the zero-phase part, before the delay line).
    n1 : int
    delay : int
        ``N~`` (round, floor - 1 or floor of ``N``).
    d : float or None
        Fractional delay the filter provides (None for RC).
    """

    scheme: str
    taps: np.ndarray
    n1: int
    delay: int
    d: float | None

    def response(self, omega) -> np.ndarray:
        """``sum_n f_n e^{-j omega n}``, ``n = n1 ..`` (:func:`synth.lti.fir_response`)."""
        return fir_response(self.taps, omega, first_index=self.n1)


def scheme_filter(scheme: str, n_period: float, *, q_taps, G=None, n1_vfd: int = -1,
                  lagrange_order: int = 3) -> SchemeFilter:
    """The filter of ``scheme`` at ``N = n_period`` samples per period (Table I)."""
    q = np.asarray(q_taps, dtype=float)
    nq = -(q.size - 1) // 2
    if scheme == "RC":
        return SchemeFilter("RC", q, nq, int(np.floor(n_period + 0.5)), None)
    if scheme == "LIFRC":
        nt = int(np.floor(n_period)) - 1
        d = float(n_period - nt)
        return SchemeFilter("LIFRC", np.convolve(lagrange_taps(d, lagrange_order), q), nq, nt, d)
    if scheme == "FDFRC":
        if G is None:
            raise ValueError("FDFRC needs the designed G")
        nt = int(np.floor(n_period))
        d = float(n_period - nt)
        return SchemeFilter("FDFRC", vfd_taps(G, d), n1_vfd, nt, d)
    raise ValueError(f"scheme: expected one of RC, LIFRC, FDFRC, got {scheme!r}")


def delay_line_error(filt: SchemeFilter, m: int) -> str | None:
    """Why the plug-in path of ``filt`` cannot be built with phase lead ``m``, or ``None``.

    The delay line ``z^-N~`` must hold the filter's ``-n1`` non-causal taps and the lead:
    ``N~ + n1 >= max(m, 1)`` (seed 000 Fig. 1, eq. 18).

    Examples
    --------
    >>> f = scheme_filter("FDFRC", 7.5, q_taps=[0.25, 0.5, 0.25], G=np.zeros((6, 11)))
    >>> delay_line_error(f, 6) is None
    True
    >>> delay_line_error(f, 7)[-32:]
    'phase lead m = 7 (needs N~ >= 8)'
    """
    need = max(m, 1) - filt.n1
    if filt.delay >= need:
        return None
    return (f"{filt.scheme}: the delay line of N~ = {filt.delay} samples is too short for the "
            f"filter's {-filt.n1} non-causal taps and the phase lead m = {m} "
            f"(needs N~ >= {need})")


def rc_stages(filt: SchemeFilter, inverse: ZPETC, kc: float) -> list[Stage]:
    """The RC path ``L = kc z^m C_i F z^-N / (1 - F z^-N)`` as two harness stages."""
    d_loop = filt.delay + filt.n1
    d_out = d_loop - inverse.m
    msg = delay_line_error(filt, inverse.m)
    if msg is not None:
        raise ProblemError(f"{msg}; lower scan_hz")
    return [Stage.loop(filt.taps, delay=d_loop),
            Stage.filter(np.convolve(filt.taps, inverse.b), inverse.a, delay=d_out, gain=kc)]


def _per_frequency(fa: np.ndarray, factor: np.ndarray) -> np.ndarray:
    """``fa * factor`` with ``factor`` (one value per frequency) along ``fa``'s first axis."""
    return fa * factor.reshape((-1,) + (1,) * (fa.ndim - 1))


@dataclass(frozen=True)
class MeasuredLoop:
    """The part of eq. (21) that does not depend on ``F``, with ``T`` closed on measured data.

    ``|1 - kc z^m C_i T(G)|``, ``T(G) = G C_f/(1 + G C_f)``, at the measured frequencies
    (0 Hz dropped: the PI integrator has its pole there), for the measured response
    ``G-hat`` (``nominal``) and for the worst plant of each uncertainty disc (``worst``,
    exact: ``T`` is a Moebius map of ``G``, :func:`synth.harness.small_gain_on_data`).
    Every eq. (21) on data is ``|F| * worst``: ``F`` does not depend on the plant.

    Attributes
    ----------
    omega : ndarray
        Measured frequencies used (rad/sample).
    nominal, worst : ndarray
        The loop factor on ``omega``.
    band_hz : tuple of float
        The measured band (all points, 0 Hz included).
    largest_gap_hz : float
        Widest spacing of the measured frequencies.
    discs : bool
        Whether the measurement has uncertainty radii.
    source : str
    """

    omega: np.ndarray
    nominal: np.ndarray
    worst: np.ndarray
    band_hz: tuple
    largest_gap_hz: float
    discs: bool
    source: str

    def note(self) -> str:
        """What a check on these points claims (for the check's description)."""
        lo, hi = self.band_hz
        disc = ("worst case over each point's uncertainty disc" if self.discs
                else "no uncertainty radii given: the measured values taken as exact")
        return (f"loop closed on the measured response {self.source} at its "
                f"{self.omega.size} measured frequencies in {lo:g}..{hi:g} Hz (0 Hz dropped: "
                f"the PI integrator's pole), {disc}; largest gap {self.largest_gap_hz:g} Hz, "
                "nothing claimed between the measured points or outside the band")

    def where(self) -> dict:
        """The measured band and the largest gap, for a check's ``where``."""
        return {"measured_band_lo_hz": self.band_hz[0], "measured_band_hi_hz": self.band_hz[1],
                "measured_largest_gap_hz": self.largest_gap_hz}


class LoopSetup:
    """What every ``vfd`` step needs: the baseline PI loop, its ZPETC inverse, the scheme loops
    and the frequency functions of eq. (19-22); the ``setup`` of the task contract.

    Parameters
    ----------
    spec : VFDSpec
        The problem (its ``filter`` with the design options applied, see ``vfd.setup``).
    simulate : bool, optional
        Run the time simulations of the sweep (None: ``[evaluation] simulate``).
    scans : sequence of float, optional
        Scan frequencies of the sweep in Hz (None: ``[evaluation] scan_hz``).

    Attributes
    ----------
    baseline : synth.harness.PluginLoop
        The PI loop without RC (:func:`synth.tasks.contract.baseline_loop`); every scheme loop
        is built from it (:meth:`plugin_loop`).
    baseline_check : synth.result.Check
        ``baseline_stability`` (Theorem 1 assumes the PI loop stable).
    closed_loop : synth.lti.DiscreteTF
        ``T = P C_f / (1 + P C_f)``.
    inverse : synth.zpetc.ZPETC
        ``C_i``, the ZPETC inverse of ``T`` with phase lead ``z^m`` (eq. 17-18).
    model : synth.lti.DiscreteTF
        The model the baseline loop, ``T`` and ``C_i`` are computed from (:meth:`_design_model`).
    measured : MeasuredLoop or None
        The loop factor closed on the plant's measurement (:func:`synth.plant.measurement_of`),
        ``None`` without one; the first member's for a family.
    members : tuple of MeasuredLoop
        One per measurement (:func:`synth.plant.measurements_of`; several for a family,
        ``[plant.measured] files = [...]``).

    Raises
    ------
    ProblemError
        When the baseline PI loop is unstable, or the plant has no parametric model (the
        ZPETC inverse needs its polynomials).

    Examples
    --------
    >>> from pathlib import Path
    >>> import synth
    >>> from synth import load_problem
    >>> root = Path(synth.__file__).resolve().parents[1]
    >>> st = LoopSetup(load_problem(root / "problems" / "fractional_rc.toml").spec)
    >>> st.baseline_check.passed, st.inverse.m   # eq. (18): m = n_c + r = 6
    (True, 6)
    """

    def __init__(self, spec: VFDSpec, *, simulate: bool | None = None, scans=None):
        self.spec = spec
        self.fs_hz = spec.fs_hz
        self.kc = spec.kc
        self.simulate = simulate
        self.scans = None if scans is None else tuple(float(f) for f in scans)
        self.controller_tf = pi_controller(spec.kp, spec.ki, spec.fs_hz)
        self.model, self.model_fit = self._design_model(spec.plant)
        model = self.model
        self.baseline, self.baseline_check = baseline_loop(model, self.controller_tf)
        self.closed_loop = feedback(model, self.controller_tf)
        self.inverse = zpetc(self.closed_loop, normalisation="beta")
        self.members = tuple(self._measured_loop(m) for m in measurements_of(spec.plant))
        self.measured = self.members[0] if self.members else None
        self._fdfrc_measured = None  # (key, arrays) of fdfrc_measured

    @staticmethod
    def _design_model(plant):
        """The one model of the design: the PI loop's poles, ``T`` and its ZPETC inverse.

        The only place a ``vfd`` setup asks for a model: ``(model, fit_info)`` from
        :func:`synth.plant.design_model` -- the plant's own model, or for a plant known only
        by its measurement (``kind = "frd"``) a rational fit of the data (``fit_info`` its
        order, delay and error over the band; the design is then certified on the data).
        """
        return design_model(plant, needed_for="the ZPETC inverse of the closed loop and the "
                                              "PI loop's poles (seed 000 eq. 17-18)")

    def _measured_loop(self, m) -> MeasuredLoop:
        keep = m.frequency_hz > 0  # the PI integrator's pole at 0 Hz
        w = m.omega[keep]
        r = None if m.radius is None else m.radius[keep]
        out = small_gain_on_data(self.unit_loop(), w, m.H[keep], radius=r)
        return MeasuredLoop(w, out.nominal, out.worst, m.band_hz, m.largest_gap_hz,
                            m.radius is not None, m.source)

    def unit_loop(self) -> PluginLoop:
        """The plug-in loop with ``F = 1``: its small gain is :meth:`loop_factor` (eq. 21).

        ``h = z^-D``, ``N_f = kc z^-(D - m) C_i`` (``D = max(m, 1)``), so
        ``|h - N_f T| = |1 - kc z^m C_i T|`` on any plant response.
        """
        d = max(self.inverse.m, 1)
        return self.baseline.with_rc([Stage.loop([1.0], delay=d),
                                      Stage.filter(self.inverse.b, self.inverse.a,
                                                   delay=d - self.inverse.m, gain=self.kc)])

    def measured_small_gain(self, filt_response, ml: MeasuredLoop | None = None
                            ) -> MeasuredSmallGain:
        """Eq. (21) on data for a filter response ``F`` on ``ml.omega`` (default
        :attr:`measured`; shape ``(n,)`` or ``(n, ...)``): ``|F|`` times the measured loop
        factor, nominal and worst (the checks need only :meth:`measured_worst`)."""
        ml = self.measured if ml is None else ml
        fa = np.abs(np.asarray(filt_response))
        return MeasuredSmallGain(_per_frequency(fa, ml.nominal), _per_frequency(fa, ml.worst))

    def measured_worst(self, filt_response, ml: MeasuredLoop | None = None) -> np.ndarray:
        """The ``worst`` of :meth:`measured_small_gain` alone: ``|F|`` times ``ml.worst``."""
        ml = self.measured if ml is None else ml
        return _per_frequency(np.abs(np.asarray(filt_response)), ml.worst)

    def fdfrc_measured(self, G, n1: int) -> tuple[np.ndarray, ...]:
        """Eq. (21) on data for FDFRC over the verification ``d`` grid, one per member.

        :meth:`measured_worst` of ``F(e^{j omega}, d)`` (:func:`~.wls.vfd_response`) at each
        member's measured frequencies, shape ``(len(ml.omega), len(d))``.  The design's
        ``small_gain_max_measured`` and the certificate's ``small_gain_FDFRC_measured`` ask
        for the same ``G``: the arrays of the last ``(G, n1)`` asked for are kept (read-only),
        any other ``G`` (e.g. stored values re-certified) is computed afresh.
        """
        G = np.asarray(G, dtype=float)
        key = (G.shape, G.tobytes(), int(n1))
        if self._fdfrc_measured is None or self._fdfrc_measured[0] != key:
            dv = verification_grids(self.spec.filter)[1]
            out = tuple(self.measured_worst(vfd_response(G, n1, ml.omega, dv), ml)
                        for ml in self.members)
            for a in out:
                a.flags.writeable = False
            self._fdfrc_measured = (key, out)
        return self._fdfrc_measured[1]

    def hz(self, omega):
        return np.asarray(omega) * self.fs_hz / (2 * np.pi)

    def h0(self, omega) -> np.ndarray:
        """``z^m C_i T = B_u B_f / beta^2`` on the unit circle (eq. 22), real in [0, 1]."""
        return self.inverse.product_response(omega)

    def loop_factor(self, omega) -> np.ndarray:
        """``|1 - kc z^m C_i T|``: the part of eq. (21) that does not depend on ``F``."""
        return np.abs(1.0 - self.kc * self.h0(omega))

    def plugin_loop(self, filt: SchemeFilter | None) -> PluginLoop:
        """The harness loop of one scheme (``None``: PI alone, the baseline loop)."""
        if filt is None:
            return self.baseline
        return self.baseline.with_rc(rc_stages(filt, self.inverse, self.kc))

    def small_gain(self, filt: SchemeFilter, omega) -> np.ndarray:
        """``|F z^-N (1 - kc z^m C_i T)| = |F| |1 - kc B_u B_f/beta^2|`` (eq. 21).

        The closed-form special case of :func:`synth.harness.small_gain` of
        ``self.plugin_loop(filt)`` (reference injection, ``h = F z^-N~``,
        ``N_f = kc z^m C_i h``, ``Gamma = T``; tests/test_harness_small_gain.py checks that
        they agree).  Factorised as ``|F|`` times :meth:`loop_factor`, which depends on
        neither ``d`` nor the period: the certificate evaluates it over every ``d`` of the
        verification grid at the cost of one FIR response per ``d``.
        """
        return np.abs(filt.response(omega)) * self.loop_factor(omega)
