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

Special cases: Li et al. [1]_ (reference injection, ``h = F z^-N~``, ``N_f = k_c z^m C_i h``,
``Gamma = T``): ``rho = |F z^-N~ (1 - k_c z^m C_i T)|``, eq. (21); the CRC of
C.-X. Li et al. (2015) [2]_ (plant-input, ``h = 0``, ``N_f = z^-(N-m) q``,
``Gamma = (P P_ZPET - z^-m)/(1 + P C)``): ``rho = |q| |P P_ZPET - z^-m| / |1 + P C|``,
eq. (12); their MRC: ``rho = |beta - (1 - beta) z^m q Gamma|``.  Where F(z,d) multiplies
both ``h`` and ``N_f`` (or ``N_f`` alone with ``h = 0``), ``rho = |F(e^{j omega}, d)| g(omega)``
with ``g`` independent of ``d`` and of the period, which gives the check over every ``d`` in
``[0, 1]``.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter", IEEE/ASME
   Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning stage
   using modified repetitive control", IEEE Transactions on Automation Science and Engineering,
   2015.
"""

from __future__ import annotations

import numpy as np

from .plugin_loop import PluginLoop
from .stages import chain_response

__all__ = ["rc_parts", "small_gain"]


def rc_parts(loop: PluginLoop, omega: np.ndarray):
    """The responses of a plug-in loop's RC chain that :func:`small_gain` combines.

    Parameters
    ----------
    loop : PluginLoop
        With at most one loop stage in its RC chain.
    omega : ndarray
        Frequencies in rad/sample.

    Returns
    -------
    h, nf, e, m : ndarray of complex
        The loop stage's open response ``h = 1 - 1/(loop stage)`` (0 without one), the
        product ``N_f`` of the filter stages, the input chain ``E`` and the feedback chain
        ``M`` (0 without one), on ``omega``.

    Raises
    ------
    ValueError
        ``loop`` is not a :class:`PluginLoop`, or its RC chain has more than one loop stage.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=10, gain=0.5), Stage.loop(delay=10)],
    ...                   fs_hz=50e3)
    >>> h, nf, e, m = rc_parts(loop, np.array([0.0]))
    >>> complex(h[0]), complex(nf[0]), complex(e[0]), complex(m[0])
    ((1+0j), (0.5+0j), (1+0j), 0j)
    """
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

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    The RC ``z^-N/(1 - z^-N)`` of Li et al. [1]_ with ``q = 1`` and no learning filter on a
    toy loop: ``rho = |z^-N (1 - T)| = |1 - T|``.

    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=10), Stage.loop(delay=10)], fs_hz=50e3)
    >>> w = np.array([0.1, 1.0])
    >>> bool(np.allclose(small_gain(loop, w), np.abs(1 - loop.baseline_complementary(w))))
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    h, nf, e, m = rc_parts(loop, omega)
    b = loop.baseline_responses(omega)
    yw, uw = (b["T0"], b["U0"]) if loop.inject == "reference" else (b["Pd"], b["Su"])
    return np.abs(h - nf * (e * yw - m * uw))
