"""The setup of a ``vfd`` run: the loop every step shares, with the task's options applied.

:func:`setup` (the contract's step 2) applies :data:`OPTIONS` to the specification
(:func:`filter_spec_with` for the ``[filter]`` keys) and builds the :class:`Setup`: the
baseline PI loop of Li et al. [1]_ Fig. 1 and its stability check, the ZPETC inverse ``C_i``
of the closed loop (eq. 17-18), the scheme loops (:mod:`.schemes`) and the frequency
functions of eq. (19-22); with a measured plant, the loop factor closed on the data
(:class:`~.measured_loop.MeasuredLoop`, one per member of a family).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np

from ...certify.measured_checks import (
    MeasuredSmallGain,
    Worst,
    small_gain_on_data,
    worst_over_chunks,
)
from ...filters.farrow import OBJECTIVES, VFDFilterSpec, verification_grids, vfd_response
from ...filters.zpetc import zpetc
from ...harness.plugin_loop import PluginLoop
from ...harness.stages import Stage
from ...lti import feedback
from ...plant import design_model, measurements_of
from ...problem.controller import baseline_controller
from ..contract import baseline_loop
from .measured_loop import MeasuredLoop, per_frequency
from .schemes import SchemeFilter, rc_stages
from .spec import VFDSpec

__all__ = ["OPTIONS", "Setup", "setup", "filter_spec_with"]

#: The keyword options of :func:`setup` (the task's ``OPTIONS``), each with its description.
OPTIONS = MappingProxyType({
    "max_gain": "|F(e^jw, d)| <= max_gain on the verification grid (method 'cvxpy' only)",
    "small_gain_margin": "eq. (21) as a constraint, |F (1 - kc z^m C_i T)| <= 1 - eps, "
                         "eps in [0, 1) (method 'cvxpy' only)",
    "objective": "'wls' (eq. 6) or 'minimax' (weighted Chebyshev; method 'cvxpy' only)",
    "simulate": "run the time simulations of the sweep (bool; default [evaluation] simulate)",
    "scans": "evaluate only these scan frequencies (list of Hz below Nyquist)",
})

#: The options that override ``[filter]`` keys.
_FILTER_OPTIONS = ("max_gain", "small_gain_margin", "objective")


def filter_spec_with(spec: VFDFilterSpec, **changes) -> VFDFilterSpec:
    """``spec`` with the given fields replaced (validated).

    Parameters
    ----------
    spec : synth.filters.farrow.VFDFilterSpec
    **changes
        Fields to replace; ``max_gain``, ``small_gain_margin`` and ``objective`` are checked.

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
    return f.tolist()


#: Complex arrays of a filter's response on a chunk of measured points alive at once
#: (the response, its modulus, the product by the loop factor, the filter's exponentials).
FILTER_TEMPORARIES = 4


def _chunk(ml: MeasuredLoop, s: slice) -> MeasuredLoop:
    """The points ``s`` of ``ml`` (what :meth:`Setup.measured_worst` reads: ``worst``)."""
    return dataclasses.replace(ml, omega=ml.omega[s], nominal=ml.nominal[s], worst=ml.worst[s])


class Setup:
    """What every ``vfd`` step needs: the baseline PI loop, its ZPETC inverse, the scheme loops
    and the frequency functions of eq. (19-22); the ``setup`` of the task contract.

    Parameters
    ----------
    spec : VFDSpec
        The problem (its ``filter`` with the design options applied, see :func:`setup`).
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
    inverse : synth.filters.zpetc.ZPETC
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
    >>> st = Setup(load_problem(root / "problems" / "fractional_rc.toml").spec)
    >>> st.baseline_check.passed, st.inverse.m   # eq. (18): m = n_c + r = 6
    (True, 6)
    """

    def __init__(self, spec: VFDSpec, *, simulate: bool | None = None, scans=None):
        self.spec = spec
        self.fs_hz = spec.fs_hz
        self.kc = spec.kc
        self.simulate = simulate
        self.scans = None if scans is None else tuple(float(f) for f in scans)
        self.controller_tf, what = baseline_controller(spec.controller, spec.kp, spec.ki,
                                                       spec.fs_hz)
        self.model, self.model_fit = self._design_model(spec.plant)
        model = self.model
        self.baseline, self.baseline_check = baseline_loop(model, self.controller_tf, what=what)
        self.closed_loop = feedback(model, self.controller_tf)
        self.inverse = zpetc(self.closed_loop, normalisation="beta")
        self.members = tuple(self._measured_loop(m) for m in measurements_of(spec.plant))
        self.measured = self.members[0] if self.members else None
        self._fdfrc_worst = None  # (key, Worst per member) of fdfrc_measured_worst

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
        factor, nominal and worst (the checks need only :meth:`measured_worst`).

        Parameters
        ----------
        filt_response : array_like, shape (n,) or (n, ...)
            ``F`` on ``ml.omega``.
        ml : MeasuredLoop, optional
            Default :attr:`measured`.
        """
        ml = self.measured if ml is None else ml
        fa = np.abs(np.asarray(filt_response))
        return MeasuredSmallGain(per_frequency(fa, ml.nominal), per_frequency(fa, ml.worst))

    def measured_worst(self, filt_response, ml: MeasuredLoop | None = None) -> np.ndarray:
        """The ``worst`` of :meth:`measured_small_gain` alone: ``|F|`` times ``ml.worst``.

        Parameters
        ----------
        filt_response : array_like, shape (n,) or (n, ...)
            ``F`` on ``ml.omega``.
        ml : MeasuredLoop, optional
            Default :attr:`measured`.
        """
        ml = self.measured if ml is None else ml
        return per_frequency(np.abs(np.asarray(filt_response)), ml.worst)

    def fdfrc_measured_worst(self, G, n1: int) -> tuple[Worst, ...]:
        """Eq. (21) on data for FDFRC over the verification ``d`` grid: the
        :class:`~synth.certify.measured_checks.Worst` of each member's :meth:`measured_worst`
        of ``F(e^{j omega}, d)`` (:func:`synth.filters.farrow.vfd_response`) at its measured
        frequencies, computed in chunks of frequencies (the points x ``d`` array is never
        formed whole).  The design's ``small_gain_max_measured`` and the certificate's
        ``small_gain_FDFRC_measured`` ask for the same ``G``: the result of the last
        ``(G, n1)`` asked for is kept, any other ``G`` (e.g. stored values re-certified) is
        computed afresh.

        Parameters
        ----------
        G : array_like, shape (L, K + 1)
            The Farrow matrix of ``F(z, d)``.
        n1 : int
            Index of the first tap of ``F``.
        """
        G = np.asarray(G, dtype=float)
        key = (G.shape, G.tobytes(), int(n1))
        if self._fdfrc_worst is None or self._fdfrc_worst[0] != key:
            dv = verification_grids(self.spec.filter)[1]
            out = tuple(self.measured_worst_over(
                lambda w, G=G: vfd_response(G, n1, w, dv), ml, columns=dv.size)
                for ml in self.members)
            self._fdfrc_worst = (key, out)
        return self._fdfrc_worst[1]

    def measured_worst_over(self, response, ml: MeasuredLoop, *, columns: int = 1) -> Worst:
        """The :class:`~synth.certify.measured_checks.Worst` of :meth:`measured_worst` of
        the filter response ``response(omega)`` (shape ``(len(omega), columns)`` or
        ``(len(omega),)``) on ``ml.omega``, a chunk of frequencies at a time.

        Parameters
        ----------
        response : callable
            ``omega -> F`` on those frequencies.
        ml : MeasuredLoop
        columns : int
            Values per frequency (the chunks' size, :data:`FILTER_TEMPORARIES` complex
            arrays of it).
        """
        return worst_over_chunks(
            lambda s: self.measured_worst(response(ml.omega[s]), _chunk(ml, s)),
            ml.omega.size, row_bytes=16 * FILTER_TEMPORARIES * max(columns, 1))

    def hz(self, omega):
        """``omega`` in Hz.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        return np.asarray(omega) * self.fs_hz / (2 * np.pi)

    def h0(self, omega) -> np.ndarray:
        """``z^m C_i T = B_u B_f / beta^2`` on the unit circle (eq. 22), real in [0, 1].

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        return self.inverse.product_response(omega)

    def loop_factor(self, omega) -> np.ndarray:
        """``|1 - kc z^m C_i T|``: the part of eq. (21) that does not depend on ``F``.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        return np.abs(1.0 - self.kc * self.h0(omega))

    def plugin_loop(self, filt: SchemeFilter | None) -> PluginLoop:
        """The harness loop of one scheme (``None``: PI alone, the baseline loop).

        Parameters
        ----------
        filt : SchemeFilter or None
        """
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

        Parameters
        ----------
        filt : SchemeFilter
        omega : array_like
            Frequencies (rad/sample).
        """
        return np.abs(filt.response(omega)) * self.loop_factor(omega)


def setup(spec: VFDSpec, **options) -> Setup:
    """The :class:`Setup` of ``spec`` with ``options`` applied.

    Parameters
    ----------
    spec : VFDSpec
    **options
        Each one of :data:`OPTIONS` (the task checks the names); ``max_gain``,
        ``small_gain_margin`` and ``objective`` replace the ``[filter]`` keys when given
        (None removes a bound), ``simulate`` and ``scans`` the ``[evaluation]`` ones.

    Raises
    ------
    ValueError
        An option out of range (the message names it).
    synth.ProblemError
        Unstable PI loop, or a plant without a model.
    """
    fs = filter_spec_with(spec.filter, **{k: options[k] for k in _FILTER_OPTIONS
                                          if k in options})
    sim = options.get("simulate")
    if sim is not None and not isinstance(sim, bool | np.bool_):
        raise ValueError(f"simulate: expected a bool, got {sim!r}")
    return Setup(dataclasses.replace(spec, filter=fs),
                 simulate=None if sim is None else bool(sim),
                 scans=_scans(options.get("scans"), spec.fs_hz))
