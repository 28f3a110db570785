"""Checks on measured plant data: the small gain of a plug-in loop closed on a measured
frequency response, exact over each point's uncertainty disc.

:func:`small_gain_on_data` is :func:`synth.harness.small_gain` with the plant response
``G`` replaced by its measurement ``G-hat`` and an uncertainty disc ``|G - G-hat| <= r``
around it; ``Gamma = E Y_w - M U_w`` is a Moebius map of ``G``, so the image of the disc is a
disc (:func:`synth.measured.uncertainty.mobius_disc`) and the worst ``rho`` over it is exact.
Nothing is claimed between the measured points: a task makes the check from the values
(:func:`synth.certify.grid.check_from_values`, over a family
:func:`synth.certify.grid.merge_members`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..harness.plugin_loop import PluginLoop
from ..harness.small_gain import rc_parts
from ..measured.uncertainty import mobius_disc

__all__ = ["MeasuredSmallGain", "small_gain_on_data"]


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

    Returns
    -------
    MeasuredSmallGain
        ``nominal`` (``rho`` with ``G-hat``) and ``worst`` (over each disc; ``nominal``
        again without radii) on ``omega``.

    Raises
    ------
    ValueError
        The controller has a pole on ``omega``, or ``loop`` is not a valid plug-in loop
        (:func:`synth.harness.small_gain.rc_parts`).

    Examples
    --------
    On data sampled from the loop's own model the nominal value is :func:`small_gain`:

    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space, small_gain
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
    h, nf, e, m = rc_parts(loop, omega)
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
