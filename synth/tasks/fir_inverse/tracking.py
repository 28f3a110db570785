"""The triangle tracking of Omidbeike et al. [1]_ Table I / Fig. 6, simulated.

* :func:`tracking` -- a triangle on each input independently, open loop
  (``u = r``) against feedforward (``u = F r``, output compared with ``r`` delayed
  by ``q``): ``e_max`` and ``e_rms`` in % of the range (Table I), and the
  cross-coupling into the other axes (Fig. 6);
* :func:`table1` -- its result in the layout of Table I.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np
from scipy import signal as sps

from ...harness.metrics import tracking_errors
from ...plant import require_model

__all__ = ["table1", "tracking"]


def _fir_filter(taps, r):
    """``u_i = sum_j a_ij * r_j`` (causal FIR matrix on signals of shape (n, m))."""
    n_out, n_in, _ = taps.shape
    u = np.zeros((r.shape[0], n_out))
    for j in range(n_in):
        if np.any(r[:, j]):
            for i in range(n_out):
                u[:, i] += sps.lfilter(taps[i, j], [1.0], r[:, j])
    return u


def tracking(plant, taps, q: int, *, triangle_hz: float, amplitude: float, periods: int,
             hysteresis=None):
    """Table I / Fig. 6 of [1]_: a triangle on each input, open loop vs feedforward.

    Errors are in % of the reference's range (``2 amplitude``): ``e = r - y`` open loop
    (``u = r``), and ``e = r(n - q) - y`` with feedforward (``u = F r``; ``G F ~ I z^-q``).

    Parameters
    ----------
    plant : ModalPlant
    taps : ndarray, shape (n, n, p)
        Causal taps of ``F``.
    q : int
        Delay.
    triangle_hz, amplitude : float
        Triangle frequency (Hz) and amplitude (units of the nominal range).
    periods : int
        Periods simulated; the last full one is the steady state.
    hysteresis : synth.harness.hysteresis.ColemanHodgdon, optional
        A copy on every input before the linear plant: the piezo nonlinearity Table I of
        [1]_ includes and a linear FIR inverse cannot undo.

    Returns
    -------
    dict
        Per input axis name: ``{ol_e_max_pct, ol_e_rms_pct, ff_e_max_pct, ff_e_rms_pct,
        ol_coupling_pct, ff_coupling_pct}`` where the coupling entries are
        ``{other output: max |y| in % of range}``.
    signals : dict
        Time series of the last period for plotting: ``t_s``, and per axis ``r``
        (= ``r_ol``, the reference), ``y_ol`` and ``y_ff`` (advanced by ``q`` so it lines
        up with ``r``: ``r - y_ff`` is the feedforward error).
    """
    model = require_model(plant, needed_for="the time simulation of the triangle tracking "
                                            "(seed 004 Table I)")
    fs = plant.fs_hz
    per = int(round(fs / triangle_hz))
    n = per * periods
    t = np.arange(n) / fs
    tri = amplitude * sps.sawtooth(2 * np.pi * triangle_hz * t + np.pi / 2, width=0.5)
    ss = slice(n - per, n)
    out, sig = {}, {"t_s": t[ss] - t[ss][0]}
    n_out, m = model.shape

    def run(u):
        if hysteresis is not None:
            u = np.column_stack([hysteresis.apply(u[:, i]) for i in range(m)])
        return model.simulate(u)

    def pct(e, r):
        """The last period's errors in % of the reference's range ``2 amplitude``."""
        return tracking_errors(e, r, period_samples=per, n_periods=1, range_=2 * amplitude)

    for j in range(m):
        r = np.zeros((n, m))
        r[:, j] = tri
        y_ol = run(r)
        y_ff = run(_fir_filter(taps, r))
        r_del = np.zeros(n)
        r_del[q:] = tri[: n - q]
        ol, ff = pct(tri - y_ol[:, j], tri), pct(r_del - y_ff[:, j], r_del)
        others = [i for i in range(n_out) if i != j]
        out[plant.inputs[j]] = {
            "output": plant.outputs[j],
            "ol_e_max_pct": ol.e_max_pct,
            "ol_e_rms_pct": ol.e_rms_pct,
            "ff_e_max_pct": ff.e_max_pct,
            "ff_e_rms_pct": ff.e_rms_pct,
            # the coupling into output i: its error against a zero reference
            "ol_coupling_pct": {plant.outputs[i]: pct(y_ol[:, i], tri).e_max_pct
                                for i in others},
            "ff_coupling_pct": {plant.outputs[i]: pct(y_ff[:, i], tri).e_max_pct
                                for i in others},
        }
        # the steady state is periodic, so advancing by q is a roll within the period
        sig[plant.inputs[j]] = {"r": tri[ss], "r_ol": tri[ss], "y_ol": y_ol[ss],
                                "y_ff": np.roll(y_ff[ss], -q, axis=0)}
    return out, sig


def table1(tracking_result: dict) -> str:
    """Format :func:`tracking` output in the layout of [1]_ Table I (OL vs FF rows).

    Parameters
    ----------
    tracking_result : dict
        The first result of :func:`tracking`.

    Examples
    --------
    >>> row = {"ol_e_max_pct": 7.8, "ol_e_rms_pct": 4.5, "ff_e_max_pct": 2.8, "ff_e_rms_pct": 1.8}
    >>> print(table1({"u_z": {"output": "d_z", **row}}))  # doctest: +NORMALIZE_WHITESPACE
                d_z
          e_max(%)  e_rms(%)
    OL        7.80      4.50
    FF        2.80      1.80
    """
    axes = list(tracking_result.values())
    head1 = "    " + "".join(f"{a['output']:^20}" for a in axes).rstrip()
    head2 = "    " + "".join(f"{'e_max(%)':>10}{'e_rms(%)':>10}" for _ in axes)
    rows = [head1, head2]
    for tag in ("ol", "ff"):
        rows.append(f"{tag.upper():<4}" + "".join(
            f"{a[tag + '_e_max_pct']:>10.2f}{a[tag + '_e_rms_pct']:>10.2f}" for a in axes))
    return "\n".join(rows)
