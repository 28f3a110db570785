"""The small-gain function of a plug-in RC loop, from :class:`PluginLoop`'s responses.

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

from dataclasses import dataclass

import numpy as np

from ..measured.uncertainty import mobius_disc
from .plugin_loop import PluginLoop
from .stages import chain_response

__all__ = ["MeasuredSmallGain", "small_gain", "small_gain_on_data"]


def _rc_parts(loop: PluginLoop, omega: np.ndarray):
    """``(h, N_f, E, M)`` of the RC chain on ``omega`` (at most one loop stage)."""
    if not isinstance(loop, PluginLoop):
        raise ValueError(f"loop: expected a PluginLoop, got {type(loop).__name__}")
    loops = [s for s in loop.rc if s.kind == "loop"]
    if len(loops) > 1:
        raise ValueError(f"loop: expected at most one loop stage in the RC chain, got "
                         f"{len(loops)}")
    e = chain_response(loop.rc_input, omega)
    m = (np.zeros(omega.shape, complex) if loop.rc_feedback is None
         else chain_response(loop.rc_feedback, omega))
    nf = chain_response([s for s in loop.rc if s.kind == "filter"], omega)
    h = 1.0 - loops[0].inverse_response(omega) if loops else np.zeros(omega.shape, complex)
    return h, nf, e, m


def small_gain(loop: PluginLoop, omega) -> np.ndarray:
    """``rho(omega) = |h - N_f Gamma|`` of a plug-in loop (see the module docstring).

    Parameters
    ----------
    loop : PluginLoop
        With at most one loop stage in its RC chain.
    omega : array_like
        Frequencies in rad/sample.

    Returns
    -------
    ndarray
        ``rho`` on ``omega``; the loop is stable when ``rho < 1`` everywhere (and the
        baseline loop and the RC stages are stable).

    Raises
    ------
    ValueError
        ``loop`` is not a :class:`PluginLoop`, or its RC chain has more than one loop stage.

    Examples
    --------
    Seed 000's RC ``z^-N/(1 - z^-N)`` with ``q = 1`` and no learning filter on a toy loop:
    ``rho = |z^-N (1 - T)| = |1 - T|``.

    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=10), Stage.loop(delay=10)], fs_hz=50e3)
    >>> w = np.array([0.1, 1.0])
    >>> bool(np.allclose(small_gain(loop, w), np.abs(1 - loop.baseline_complementary(w))))
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    h, nf, e, m = _rc_parts(loop, omega)
    b = loop.baseline_responses(omega)
    yw, uw = (b["T0"], b["U0"]) if loop.inject == "reference" else (b["Pd"], b["Su"])
    return np.abs(h - nf * (e * yw - m * uw))


@dataclass(frozen=True)
class MeasuredSmallGain:
    """``rho`` of a plug-in loop closed on measured plant data (:func:`small_gain_on_data`).

    Attributes
    ----------
    nominal : ndarray
        ``rho`` with the measured response ``G-hat`` itself.
    worst : ndarray
        The largest ``rho`` over each point's uncertainty disc ``|G - G-hat| <= r``
        (equal to ``nominal`` without radii); ``inf`` where the disc reaches the pole of the
        loop (``1 - K_y G = 0``: the data cannot exclude an unstable baseline there).
    """

    nominal: np.ndarray
    worst: np.ndarray


def small_gain_on_data(loop: PluginLoop, omega, response, radius=None) -> MeasuredSmallGain:
    """``rho = |h - N_f Gamma(G)|`` with the plant response ``G`` measured on ``omega``.

    ``Gamma = E Y_w - M U_w`` is a Moebius map of the plant response: with the
    controller's ``K_r, K_y``, ``Gamma = (E K_r G - M K_r)/(1 - K_y G)`` for reference
    injection and ``(E G - M)/(1 - K_y G)`` at the plant input.  The image of an
    uncertainty disc under it is a disc (:func:`synth.measured.uncertainty.mobius_disc`)
    with centre ``c`` and radius ``r_Gamma``, so the worst ``rho`` over the disc is
    ``|h - N_f c| + |N_f| r_Gamma`` -- exact, not a bound.  Nothing is claimed between
    the measured points.

    Parameters
    ----------
    loop : PluginLoop
        The loop (its plant model, if any, is not used).
    omega : array_like
        The measured frequencies (rad/sample), none at a pole of the controller.
    response : array_like of complex
        The measured ``G-hat`` on ``omega``.
    radius : array_like, optional
        The uncertainty disc radius of each point.

    Examples
    --------
    On data sampled from the loop's own model the nominal value is :func:`small_gain`:

    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=10, gain=0.5), Stage.loop(delay=10)],
    ...                   fs_hz=50e3)
    >>> w = np.array([0.1, 1.0])
    >>> g = 0.5 / (np.exp(1j * w) - 0.5)
    >>> out = small_gain_on_data(loop, w, g, radius=[0.0, 0.01])
    >>> bool(np.allclose(out.nominal, small_gain(loop, w)))
    True
    >>> bool(out.worst[0] == out.nominal[0] and out.worst[1] > out.nominal[1])
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    g = np.asarray(response, dtype=complex).reshape(omega.shape)
    h, nf, e, m = _rc_parts(loop, omega)
    kr, ky = loop.controller_response(omega)
    if not (np.all(np.isfinite(kr)) and np.all(np.isfinite(ky))):
        raise ValueError("omega: the controller has a pole on the measured grid (an "
                         "integrator at omega = 0?); drop that point")
    if loop.inject == "reference":
        alpha, beta = e * kr, -m * kr
    else:
        alpha, beta = e, -m
    gamma, delta = -ky, np.ones(omega.shape, complex)
    nominal = np.abs(h - nf * (alpha * g + beta) / (gamma * g + delta))
    if radius is None:
        return MeasuredSmallGain(nominal, nominal.copy())
    centre, r_gamma = mobius_disc(g, np.asarray(radius, dtype=float).reshape(omega.shape),
                                  alpha, beta, gamma, delta, strict=False)
    worst = np.where(np.isfinite(r_gamma), np.abs(h - nf * centre) + np.abs(nf) * r_gamma,
                     np.inf)
    return MeasuredSmallGain(nominal, worst)
