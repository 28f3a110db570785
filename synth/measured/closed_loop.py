"""The plant recovered from a measured closed loop: ``P = T / (C (1 - T))``.

A lab whose controller already runs on the stage measures the loop as it runs, without
opening it: the complementary sensitivity ``T = P C / (1 + P C)`` from the reference to the
output (``[plant.measured] loop = "closed"``).  With the controller ``C`` known, the plant on
the measured points is

.. math::  P = \\frac{T}{C\\,(1 - T)} = \\frac{1}{C}\\Big(\\frac{1}{1 - T} - 1\\Big),

a Moebius map of ``T``: an uncertainty disc ``|T - T_k| <= r_k`` maps exactly onto a disc
(:func:`synth.measured.uncertainty.mobius_disc`) as long as it does not hold ``T = 1``.  Where the
disc reaches ``T = 1`` -- ``|1 - T_k| <= r_k``, within :data:`RECOVERY_TOL` -- or ``C`` has a
pole (an integrator at 0 Hz, where ``T = 1``), ``P`` is unbounded or undetermined there: the
point is dropped, and named in the recovered measurement's ``source`` so that every check on
the data says so.
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError
from .response import MeasuredResponse
from .uncertainty import mobius_disc

__all__ = ["RECOVERY_TOL", "open_loop_from_closed"]

#: A point is kept when its disc stays this far (times ``max(1, |T|)``) from ``T = 1``.
RECOVERY_TOL = 1e-6


def open_loop_from_closed(m: MeasuredResponse, controller, *,
                          tol: float = RECOVERY_TOL) -> MeasuredResponse:
    """The plant's response on the points of a measured closed loop ``T``.

    Parameters
    ----------
    m : MeasuredResponse
        The measured ``T`` (SISO, discrete time, at the controller's rate).
    controller : synth.lti.DiscreteTF
        The controller ``C`` that ran during the measurement.
    tol : float
        How far from ``T = 1`` a point's disc must stay (relative to ``max(1, |T|)``).

    Returns
    -------
    MeasuredResponse
        ``P`` on the points kept (the disc images as its radii), ``loop = "open"``, its
        ``source`` naming the closed-loop file and every point dropped.

    Raises
    ------
    synth.ProblemError
        A MIMO or continuous-time measurement, another sampling rate, or fewer than two
        points left.

    Examples
    --------
    >>> from synth.lti import DiscreteTF, feedback, pi_controller
    >>> p, c = DiscreteTF([0.5], [1.0, -0.5], 1e3), pi_controller(0.1, 300.0, 1e3)
    >>> f = np.array([0.0, 50.0, 100.0, 200.0])
    >>> t = feedback(p, c).frequency_response(2 * np.pi * f / 1e3)
    >>> pm = open_loop_from_closed(MeasuredResponse(f, t, fs_hz=1e3, loop="closed"), c)
    >>> pm.frequency_hz.tolist(), bool(np.allclose(pm.H, p.frequency_response(pm.omega)))
    ([50.0, 100.0, 200.0], True)
    """
    where = m.source
    if m.H.ndim != 1:
        raise ProblemError(f"{where}: a closed-loop measurement must be SISO (T of one loop), "
                           f"got {m.shape[0]} x {m.shape[1]}", key="plant.loop")
    if m.fs_hz is None or abs(m.fs_hz - controller.fs_hz) > 1e-9 * controller.fs_hz:
        raise ProblemError(f"{where}: a closed-loop measurement needs the controller's rate "
                           f"fs_hz = {controller.fs_hz:g}, got {m.fs_hz}", key="plant.loop")
    t = m.H
    r = np.zeros(t.shape) if m.radius is None else m.radius
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        c = controller.frequency_response(m.omega)
    one = 1.0 - t
    ok = np.isfinite(c) & (np.abs(c) > 0) & (np.abs(one) - r > tol * np.maximum(1.0,
                                                                                 np.abs(t)))
    if np.count_nonzero(ok) < 2:
        raise ProblemError(f"{where}: only {np.count_nonzero(ok)} of {t.size} points of the "
                           "closed loop give the plant (|1 - T| too small elsewhere)",
                           key="plant.loop")
    # P = T / (-C T + C): the disc's image under that Moebius map
    p, rp = mobius_disc(t[ok], r[ok], 1.0, 0.0, -c[ok], c[ok])
    rp = None if m.radius is None else rp
    return MeasuredResponse(m.frequency_hz[ok], p, rp, fs_hz=m.fs_hz,
                            source=_recovered_source(m, ok), fit_options=m.fit_options)


def _recovered_source(m: MeasuredResponse, ok: np.ndarray) -> str:
    """``source`` of the recovered plant: the file, and the points dropped (at most five)."""
    dropped = m.frequency_hz[~ok]
    text = f"{m.source} (closed loop T; plant P = T/(C (1 - T))"
    if dropped.size:
        shown = ", ".join(f"{f:g}" for f in dropped[:5]) + (", ..." if dropped.size > 5 else "")
        text += (f"; {dropped.size} of {ok.size} points dropped where T is within the "
                 f"recovery tolerance of 1 or C has a pole: {shown} Hz")
    return text + ")"
