"""Digital implementation of Eielsen et al.'s scheme [1]_ (Sec. 5.2) on the shared harness.

The analog chain between the DAC and the ADC -- reconstruction filter ``W_r``,
plant ``G``, anti-aliasing filter ``W_a`` -- is sampled exactly (ZOH) as one
plant ``G-bar = W_r G W_a`` (Fig. 5a): the DSP sees ``y_m = W_a y`` and forms the
measured error ``e = r - y_m`` that Table 5 reports.  The PI runs in the DSP
(``C(z) = k_p + k_i T_s/(z - 1)``), the plug-in RC adds ``w = Gamma e`` to the
reference (reference injection; ``u = C(e + w)``, eq. 6).

``Gamma = R e^{-tilde_tau s}/(1 - Q e^{-tilde_tau s})`` (eq. 5) maps onto the
harness chain as two stages sharing the delay ``tilde_tau fs = D + d``
(integer ``D`` in a ring buffer, fractional remainder ``d`` by a Thiran allpass
``A_d(z)``, their ref. 45: :mod:`synth.filters.thiran`)::

    v = e + z^-D (Q_d A_d) v        Stage.loop(Q_d A_d, delay=D)
    w = z^-D (R_d A_d) v            Stage.filter(R_d A_d, delay=D)

``Q_d``, ``R_d`` are bilinear (Tustin) images of ``Q(s)`` and ``R(s)``
(:func:`tustin`): at ``fs = 100 kHz`` their phase at the harmonics (<= 2 kHz) matches
the analog filters that ``delta*`` was tuned for.  They are mapped factor by factor
(:func:`tustin_zpk`: each zero and pole ``r`` to ``(1 + r/2fs)/(1 - r/2fs)``) and the two
stages keep the factors of ``Q_d A_d`` and ``R_d A_d``
(:meth:`~synth.harness.stages.Stage.from_factors`): at 100 kHz the poles of ``Q_d`` crowd
``z = 1``, where the expanded polynomials lose their digits (docs/design-notes.md,
*Conditioning: where polynomials remain*).

The analog chain ``G-bar`` from the plant and its filters is
:func:`synth.filters.analog.analog_chain`, the Thiran all-pass and the delay split
:mod:`synth.filters.thiran` (filters other tasks share); here :func:`dsp_plant` (the
discrete plant the DSP sees at ``fs``), :func:`digital_loop` (the sampled loop with the
RC of eq. 5), :func:`tustin` and :func:`tustin_zpk`.  The plant's
polynomials are needed only here (the ZOH sampling of the time simulation), so they are
asked for through :func:`synth.plant.require_model`.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

import numpy as np

from ...filters.analog import analog_chain
from ...filters.thiran import delay_split, thiran_zpk
from ...harness.metrics import tracking_errors
from ...harness.plugin_loop import PluginLoop
from ...harness.signals import modified_triangle
from ...harness.simulate import simulate
from ...harness.stages import Stage
from ...harness.statespace import StateSpace, pi_state_space
from ...plant import require_model

__all__ = ["digital_loop", "dsp_plant", "run_scan", "tustin", "tustin_zpk", "zoh_plant"]


def zoh_plant(g_bar, fs_hz: float) -> StateSpace:
    """Exact (ZOH) sampling of ``G-bar = W_r G W_a`` as a state space (D = 0).

    Parameters
    ----------
    g_bar : synth.plant.Plant
        The continuous analog chain (:func:`~synth.filters.analog.analog_chain`); its model
        is required.
    fs_hz : float
    """
    model = require_model(g_bar, needed_for="the ZOH sampling of the digital implementation "
                                            "(seed 003 Sec. 5.2)", key="plant")
    # sampled in factors and realised as a cascade of sections (synth.factored): the
    # companion form of the 6th-order chain at 100 kHz has its poles crowding z = 1
    a, b, c, _ = model.discretize(fs_hz, "zoh").to_ss()
    return StateSpace(a, b, c, np.zeros((1, 1)))


def dsp_plant(plant, *, filter_order: int, omega_c_rad_s: float, fs_hz: float) -> StateSpace:
    """The discrete plant the DSP sees at ``fs``: ``W_r G W_a`` sampled by ZOH (Fig. 5a).

    From the DAC sample ``u[k]`` (held) to the ADC sample ``y_m[k] = (W_a y)(k T_s)``.

    Parameters
    ----------
    plant : synth.plant.Plant
        The continuous stage ``G(s)`` (its model is required).
    filter_order : int
        Order of ``W_a = W_r`` (2: eq. 17, 1: eq. 18).
    omega_c_rad_s : float
        Their cutoff (the tuned ``omega_c``, Table 2).
    fs_hz : float

    Returns
    -------
    synth.harness.statespace.StateSpace
        Discrete, ``D = 0``; its frequency response is in rad/sample.

    Examples
    --------
    Well below the filters' cutoff it follows ``G`` (Eielsen et al. [1]_ Table 1, PI filters of
    Table 2), here at 0.1 Hz:

    >>> from synth.lti import ContinuousTF
    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
    >>> p = dsp_plant(g, filter_order=2, omega_c_rad_s=2 * np.pi * 744.0, fs_hz=1e5)
    >>> h = p.frequency_response([2 * np.pi * 0.1 / 1e5])[0, 0, 0]
    >>> bool(abs(h / g.frequency_response(2 * np.pi * 0.1) - 1) < 1e-3)
    True
    """
    return zoh_plant(analog_chain(plant, filter_order, omega_c_rad_s), fs_hz)


def tustin(system, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The bilinear (Tustin) image of a continuous filter at ``fs_hz``.

    Parameters
    ----------
    system : ContinuousTF
        A proper filter designed by the task (``Q``, ``R``, ``W_T``).
    fs_hz : float

    Returns
    -------
    (b, a) : ndarray
        Equal-length coefficients in powers of ``z^-1`` with ``a[0] = 1`` (as
        :class:`~synth.harness.stages.Stage` runs them).

    Examples
    --------
    >>> from synth.lti import ContinuousTF
    >>> b, a = tustin(ContinuousTF([1.0], [1.0, 1.0]), 2.0)     # 1/(s+1), s = 4 (z-1)/(z+1)
    >>> b.tolist(), a.tolist()
    ([0.2, 0.2], [1.0, -0.6])
    """
    zeros, poles, gain = tustin_zpk(system, fs_hz)
    b = gain * (np.real(np.poly(zeros)) if zeros.size else np.ones(1))
    a = np.real(np.poly(poles)) if poles.size else np.ones(1)
    n = max(b.size, a.size)  # equal length: z and z^-1 conventions coincide
    return np.pad(b, (n - b.size, 0)), np.pad(a, (n - a.size, 0))


def tustin_zpk(system, fs_hz: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The bilinear (Tustin) image of a continuous filter at ``fs_hz``, in factors.

    ``s = c (z - 1)/(z + 1)``, ``c = 2 fs``, maps a factor ``s - r`` to
    ``(c - r)(z - r_d)/(z + 1)`` with ``r_d = (c + r)/(c - r)``; a proper filter with
    ``n_p`` poles and ``n_z`` zeros gets ``n_p - n_z`` zeros at ``z = -1``.  No polynomial is
    formed: the poles of ``Q_d`` at 100 kHz crowd ``z = 1`` (:func:`tustin` expands these
    factors).

    Parameters
    ----------
    system : ContinuousTF
        A proper filter (its :meth:`~synth.lti.ContinuousTF.zpk`: the stored factors of a
        :func:`~synth.lti.butterworth`, or the roots of ``num``/``den``).
    fs_hz : float

    Returns
    -------
    (zeros, poles, gain)
        ``b(z^-1)/a(z^-1) = gain prod(1 - z_i z^-1)/prod(1 - p_i z^-1)`` (the causal form
        of :meth:`~synth.harness.stages.Stage.from_factors`), ``gain = k prod(c - z_i)/
        prod(c - p_i)``.

    Examples
    --------
    >>> from synth.lti import ContinuousTF
    >>> z, p, k = tustin_zpk(ContinuousTF([1.0], [1.0, 1.0]), 2.0)   # 1/(s+1), c = 4
    >>> z.real.tolist(), p.real.tolist(), round(k, 12)
    ([-1.0], [0.6], 0.2)
    """
    z, p, k = system.zpk()
    z = np.atleast_1d(np.asarray(z, complex))
    p = np.atleast_1d(np.asarray(p, complex))
    if z.size > p.size:
        raise ValueError(f"tustin: expected a proper filter, got {z.size} zeros and "
                         f"{p.size} poles")
    c = 2.0 * float(fs_hz)
    zeros = np.concatenate([_bilinear_roots(z, c), -np.ones(p.size - z.size, complex)])
    poles = _bilinear_roots(p, c)
    gain = complex(k * np.prod(c - z) / np.prod(c - p))
    return zeros, poles, float(gain.real)


def _bilinear_roots(r: np.ndarray, c: float) -> np.ndarray:
    """``(c + r)/(c - r)``, the real roots in real arithmetic (numpy's complex division
    rounds a real quotient differently)."""
    out = np.empty(r.shape, complex)
    real = r.imag == 0
    out[real] = (c + r[real].real) / (c - r[real].real)
    out[~real] = (c + r[~real]) / (c - r[~real])
    return out


def digital_loop(g_bar, kp: float, ki: float, fs_hz: float, *, q=None, r=None,
                 total_delay_s: float | None = None, thiran_order: int = 2) -> PluginLoop:
    """The sampled loop of Fig. 5a, with the RC of eq. (5) when ``q``, ``r`` are given.

    Parameters
    ----------
    g_bar : ContinuousTF
        ``W_r G W_a`` (:func:`~synth.filters.analog.analog_chain`), sampled by ZOH
        (:func:`zoh_plant`; the plant of the loop is :func:`dsp_plant`).
    kp, ki : float
        ``C(z) = kp + ki Ts/(z - 1)`` (``kp = 0``: the I law).
    fs_hz : float
    q, r : ContinuousTF, optional
        ``Q(s)``, ``R(s)`` (Tustin-discretised); without them the PI loop alone.
    total_delay_s : float, optional
        ``tilde_tau_p = tau_p - delta`` (needed with ``q``, ``r``).
    thiran_order : int
        Order of the Thiran all-pass of the fractional delay
        (:func:`synth.filters.thiran.thiran`).

    Returns
    -------
    synth.harness.PluginLoop
        Sampled at ``fs_hz``; the RC (when given) injected at the reference.
    """
    plant = zoh_plant(g_bar, fs_hz)
    ctrl = pi_state_space(kp, ki, fs_hz)
    if q is None:
        return PluginLoop(plant, ctrl, fs_hz=fs_hz)
    if r is None or total_delay_s is None:
        raise ValueError("r, total_delay_s: expected both with q")
    big, frac = delay_split(total_delay_s * fs_hz, thiran_order)
    tz, tp, tk = thiran_zpk(frac, thiran_order)
    stages = []
    for kind, tf in (("loop", q), ("filter", r)):   # Q_d A_d and R_d A_d, in factors
        z, p, k = tustin_zpk(tf, fs_hz)
        stages.append(Stage.from_factors(kind, np.concatenate([z, tz]),
                                         np.concatenate([p, tp]), k * tk, delay=big))
    return PluginLoop(plant, ctrl, stages, inject="reference", fs_hz=fs_hz)


def run_scan(loop: PluginLoop, scan_hz: float, linear_range_um: float, h: float, *,
             periods: int, window_periods: int) -> dict:
    """Simulate one modified-triangle scan; Table 5 norms of the steady-state measured error.

    ``ME rel.`` is relative to the maximum of the reference and ``RMSE rel.`` to its
    rms (Sec. 5.4).

    Parameters
    ----------
    loop : synth.harness.PluginLoop
    scan_hz : float
        Fundamental of the triangle (Hz).
    linear_range_um : float
        ``2 lambda`` of the modified triangle (um).
    h : float
        ``lambda/alpha``.
    periods : int
        Periods simulated.
    window_periods : int
        The last periods, over which the norms are taken.

    Returns
    -------
    dict
        ``me_um, rmse_um, me_rel_pct, rmse_rel_pct`` and ``samples``.
    """
    fs = loop.fs_hz
    ref = modified_triangle(linear_range_um / h, scan_hz, fs, h, n_periods=periods)
    res = simulate(loop, ref)
    if not np.all(np.isfinite(res.e)):
        return {"me_um": None, "rmse_um": None, "me_rel_pct": None, "rmse_rel_pct": None,
                "samples": int(ref.size), "diverged": True}
    m = tracking_errors(res.e, ref, period_samples=fs / scan_hz, n_periods=window_periods)
    rw = ref[m.window]
    return {"me_um": m.e_max, "rmse_um": m.e_rms,
            "me_rel_pct": 100.0 * m.e_max / float(np.max(np.abs(rw))),
            "rmse_rel_pct": 100.0 * m.e_rms / float(np.sqrt(np.mean(rw ** 2))),
            "samples": int(ref.size), "diverged": False}
