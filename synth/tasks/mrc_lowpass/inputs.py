"""Whole-file cross-checks and resource estimates of an ``mrc_lowpass`` problem.

The optional contract functions :func:`validate` and :func:`sizes`, called by
:func:`synth.problem.load_problem` once every section is parsed.
"""

from __future__ import annotations

from ...errors import ProblemError
from ...problem.guards import PointGrid, Size, array_bytes, largest, measured_sizes

__all__ = ["validate", "sizes"]


def validate(spec) -> None:
    """The triangles' highest odd harmonic ``(2 harmonics - 1) scan_hz`` below Nyquist.

    Parameters
    ----------
    spec : MRCSpec

    Raises
    ------
    synth.ProblemError
        Naming ``evaluation.harmonics``.
    """
    ev = spec.evaluation
    if ev is None:
        return
    top = (2 * ev["harmonics"] - 1) * max(ev["scan_hz"])
    if not top < spec.fs_hz / 2:
        raise ProblemError(f"the triangles' {ev['harmonics']} odd harmonics reach {top:g} Hz "
                           f"at scan {max(ev['scan_hz']):g} Hz: expected below fs/2 = "
                           f"{spec.fs_hz / 2:g} Hz", key="evaluation.harmonics")


def sizes(spec) -> list[Size]:
    """The design / verification grids by the family ``i = 1..i_max``, the arrays of the
    measured points (:class:`~.bounds.MeasuredBounds`, and with ``bounds_from`` ``"measured"``
    or ``"both"`` the LPs' rows on them) and the records.

    Parameters
    ----------
    spec : MRCSpec
    """
    nv = 8 * spec.grid_points
    out = [Size("lowpass.grid_points", 8 * array_bytes(nv, spec.i_max + 2),
                f"the verification grid ({nv} frequencies x {spec.i_max} filters)")]
    grids = []
    if spec.bounds_from != "model":  # a constraint per measured point in the LPs
        grids.append(PointGrid("the design's constraints on the measured points (a row per "
                               "point and coefficient)",
                               max(spec.i_max + 2, spec.fir_half_length + 1), chunked=False,
                               arrays=8, itemsize=8, key="lowpass.bounds_from"))
    out += measured_sizes(spec.plant, grids, point_arrays=16)
    ev = spec.evaluation
    if ev is not None:
        n = spec.fs_hz / min(ev["scan_hz"])
        out.append(Size(largest({"evaluation.periods": ev["periods"],
                                 "evaluation.scan_hz": n}),
                        array_bytes(n, ev["periods"], 32, itemsize=8),
                        f"the simulated records ({ev['periods']} periods of {n:.6g} samples)"))
        ni = spec.fs_hz / ev["impulse_scan_hz"]
        per = ev["impulse_at_period"] + ev["impulse_periods_after"]
        out.append(Size(largest({"evaluation.impulse.at_period": ev["impulse_at_period"],
                                 "evaluation.impulse.periods_after":
                                     ev["impulse_periods_after"],
                                 "evaluation.impulse.scan_hz": ni}),
                        array_bytes(ni, per, 32, itemsize=8),
                        f"the impulse records ({per} periods of {ni:.6g} samples)"))
    return out
