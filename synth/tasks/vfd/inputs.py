"""Whole-file cross-checks and resource estimates of a ``vfd`` problem (contract hooks).

:func:`validate` and :func:`sizes` are the optional contract functions called by
:func:`synth.problem.load_problem` once every section is parsed
(docs/tasks/adding-a-task.md); they allocate nothing.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np

from ...certify.grid import refine_count
from ...errors import ProblemError
from ...filters.farrow import D_FACTOR, filter_sizes
from ...problem.guards import (
    PointGrid,
    Size,
    array_bytes,
    largest,
    measured_points,
    measured_sizes,
)

__all__ = ["validate", "sizes", "record_sizes", "measured_point_sizes"]


def record_sizes(fs_hz: float, scan_hz, periods: int, *, prefix: str = "evaluation",
                 signals: int = 32) -> list[Size]:
    """Simulated records: ``periods`` periods of the slowest scan, ``signals`` at once.

    Parameters
    ----------
    fs_hz : float
        Sampling rate (Hz).
    scan_hz : sequence of float
        Scan frequencies (Hz); empty: no records.
    periods : int
        Periods simulated per scan.
    prefix : str, default "evaluation"
        Section of the keys named.
    signals : int, default 32
        Records of that length held at once.
    """
    if not scan_hz:
        return []
    n = fs_hz / min(scan_hz)
    key = largest({f"{prefix}.periods": periods, f"{prefix}.scan_hz": n})
    return [Size(key, array_bytes(n, periods, signals, itemsize=8),
                 f"the simulated records ({periods} periods of {n:.6g} samples)")]


def validate(spec) -> None:
    """Each ``[evaluation] scan_hz`` slow enough for every scheme's delay line.

    The plug-in path needs ``N~ + n1 >= m`` (:func:`~synth.tasks.vfd.schemes.delay_line_error`):
    ``N = fs/scan_hz`` samples per period against the filter's non-causal taps and the lead
    ``m`` of the learning filter ``z^m C_i`` (Li et al. [1]_ eq. 17-18, the ZPETC of the PI loop).
    A plant known only by its data gets its ``m`` from a fit, at design time (the check
    repeats when the loops are built).  Nyquist and the sample period are per-section checks
    of :func:`~synth.tasks.vfd.spec.parse_spec`.

    Parameters
    ----------
    spec : VFDSpec

    Raises
    ------
    synth.ProblemError
        Naming ``evaluation.scan_hz``, the fastest rate allowed and the one given.
    """
    ev = spec.evaluation
    model = getattr(spec.plant, "model", None)
    if ev is None or model is None:
        return
    from ...filters.zpetc import zpetc
    from ...lti import feedback
    from ...problem.controller import baseline_controller
    from .schemes import FRACTIONAL_SCHEMES, delay_line_error, scheme_filter

    ctrl = baseline_controller(spec.controller, spec.kp, spec.ki, spec.fs_hz)[0]
    m = zpetc(feedback(model, ctrl), normalisation="beta").m
    g = np.zeros((spec.filter.length, spec.filter.k + 1))
    for f in ev["scan_hz"]:
        for name in FRACTIONAL_SCHEMES[1:]:
            filt = scheme_filter(name, spec.fs_hz / f, q_taps=spec.q_taps, G=g,
                                 n1_vfd=spec.filter.n1, lagrange_order=spec.lagrange_order)
            msg = delay_line_error(filt, m)
            if msg is not None:
                raise ProblemError(
                    f"expected scan rates with N = fs/scan_hz = {spec.fs_hz:g}/scan_hz samples "
                    f"long enough for every scheme, got {f:g} Hz (N = {spec.fs_hz / f:.6g}): "
                    f"{msg}; lower scan_hz", key="evaluation.scan_hz")


def measured_point_sizes(spec) -> list[Size]:
    """What a ``vfd`` design forms from the plant's measured points (none without them).

    The loop closed on each member's data (:class:`~.measured_loop.MeasuredLoop`), eq. (21)
    on data over the points x the verification ``d`` grid (FDFRC's ``F(e^jw, d)``, LIFRC's
    Lagrange filters: a chunk of frequencies at a time,
    :meth:`~.setup.Setup.measured_worst_over`) and, with ``small_gain_margin``, the design's
    constraint per point and ``d`` (:func:`synth.filters.farrow_cvxpy.g_cvxpy`'s
    ``extra_points``: formed whole, four real points x ``d`` arrays and their local maxima).

    Parameters
    ----------
    spec : VFDSpec
    """
    from .setup import FILTER_TEMPORARIES

    if not measured_points(spec.plant):
        return []
    n_d = refine_count(spec.filter.s_d + 1, D_FACTOR)  # verification_grids' d, not formed
    grids = [PointGrid("eq. (21) on the measured points x the d grid", n_d,
                       arrays=FILTER_TEMPORARIES, key="filter.s_d")]
    if spec.filter.small_gain_margin is not None:
        grids.append(PointGrid("the design's eq. (21) constraints on the measured points x "
                               "the d grid", n_d, chunked=False, arrays=6, itemsize=8,
                               key="filter.s_d"))
    return measured_sizes(spec.plant, grids)


def sizes(spec) -> list[Size]:
    """:class:`~synth.problem.guards.Size` estimates of a ``vfd`` problem.

    Parameters
    ----------
    spec : VFDSpec
    """
    out = filter_sizes(spec.filter) + measured_point_sizes(spec)
    ev = spec.evaluation
    if ev is not None:
        out += record_sizes(spec.fs_hz, ev["scan_hz"], ev["periods"])
    return out
