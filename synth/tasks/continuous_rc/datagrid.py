"""A continuous ``continuous_rc`` stage on its measured grid (Eielsen et al. [1]_ on data).

A :class:`~synth.measured.response.MeasuredResponse` is known only at its measured
frequencies; these helpers restrict it to a band or to a subset of its points so that the
task's loop formulas (:func:`~.damping.loop_responses`) run on the data, and word what a
check on the measured points claims.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

import numpy as np

from ...measured import MeasuredResponse

__all__ = ["band_note", "in_band", "nominal_measurement", "on_grid"]

_RTOL = 1e-12


def in_band(m: MeasuredResponse, band_hz) -> MeasuredResponse:
    """The measured points with ``band_hz[0] <= f <= band_hz[1]`` (all of them when it covers).

    Parameters
    ----------
    m : MeasuredResponse
    band_hz : (float, float)
        ``(lo, hi)`` in Hz.

    Examples
    --------
    >>> m = MeasuredResponse([1.0, 10.0, 100.0], [1.0, 0.5, 0.1])
    >>> in_band(m, (5.0, 1e3)).frequency_hz.tolist()
    [10.0, 100.0]
    """
    f = m.frequency_hz
    keep = (f >= band_hz[0] * (1 - _RTOL)) & (f <= band_hz[1] * (1 + _RTOL))
    if keep.all():
        return m
    return _subset(m, keep)


def _subset(m: MeasuredResponse, keep) -> MeasuredResponse:
    return MeasuredResponse(m.frequency_hz[keep], m.H[keep],
                            None if m.radius is None else m.radius[keep], fs_hz=m.fs_hz,
                            source=m.source)


def nominal_measurement(plant) -> MeasuredResponse:
    """The measurement a plant without a model is designed on: its one measurement, or for
    a family known only by its data (:class:`~synth.measured.family.MeasuredFamily`) its
    :attr:`~synth.measured.family.MeasuredFamily.nominal` member (the one nearest the
    family's mean response, the member :func:`synth.plant.design_model` fits).

    Parameters
    ----------
    plant : synth.plant.Plant or MeasuredResponse or MeasuredFamily

    Examples
    --------
    >>> from synth.measured.family import MeasuredFamily
    >>> ms = [MeasuredResponse([1.0, 10.0], [g, g], source=f"{g}.csv") for g in (1.1, 1.0, 0.8)]
    >>> nominal_measurement(MeasuredFamily(ms)).source, nominal_measurement(ms[0]) is ms[0]
    ('1.0.csv', True)
    """
    members = getattr(plant, "measurements", None)
    if getattr(plant, "model", None) is None and members is not None and len(members) > 1:
        return members[plant.nominal]
    return plant.measurement


def on_grid(plant, omega_rad_s):
    """``plant`` itself when it has a model (any grid), else its measurement on ``omega``
    (a data-only family's nominal member, :func:`nominal_measurement`).

    ``omega_rad_s`` must be a subset of the measured grid (rad/s).

    Parameters
    ----------
    plant : synth.plant.Plant or MeasuredResponse or MeasuredFamily
    omega_rad_s : array_like
        Frequencies (rad/s).

    Raises
    ------
    ValueError
        A frequency of ``omega_rad_s`` was not measured.

    Examples
    --------
    >>> m = MeasuredResponse([1.0, 10.0, 100.0], [1.0, 0.5, 0.1])
    >>> on_grid(m, m.omega[1:]).H.tolist()
    [(0.5+0j), (0.1+0j)]
    """
    if getattr(plant, "model", None) is not None:
        return plant
    m = nominal_measurement(plant)
    w = np.asarray(omega_rad_s, dtype=float)
    ref = m.omega
    if w.shape == ref.shape and np.allclose(w, ref, rtol=_RTOL, atol=0.0):
        return m
    idx = np.clip(np.searchsorted(ref, w), 0, ref.size - 1)
    lo = np.clip(idx - 1, 0, ref.size - 1)
    idx = np.where(np.abs(ref[lo] - w) < np.abs(ref[idx] - w), lo, idx)
    if not np.allclose(ref[idx], w, rtol=_RTOL, atol=0.0):
        return m.frequency_response(w)  # raises: the grid is not the measured one
    keep = np.zeros(ref.size, bool)
    keep[idx] = True
    return _subset(m, keep)


def band_note(m: MeasuredResponse, band_hz=None) -> str:
    """``"on the measured points (lo-hi Hz, largest gap g Hz): nothing is claimed
    between them"`` and, when the task's band is wider, what is left out.

    Parameters
    ----------
    m : MeasuredResponse
    band_hz : (float, float), optional
        The task's band (Hz).
    """
    lo, hi = m.band_hz
    note = (f"on the {len(m)} measured points ({lo:g}-{hi:g} Hz, largest gap "
            f"{m.largest_gap_hz:.4g} Hz): nothing is claimed between them")
    if band_hz is not None and (band_hz[0] < lo * (1 - 1e-9) or band_hz[1] > hi * (1 + 1e-9)):
        note += (f", nor in the design band {band_hz[0]:g}-{band_hz[1]:g} Hz outside the "
                 "measured one")
    return note
