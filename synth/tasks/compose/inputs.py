"""Whole-file cross-checks and resource estimates of a ``compose`` problem.

The task's :meth:`~synth.tasks.contract.Task.validate` and
:meth:`~synth.tasks.contract.Task.sizes` hooks (:class:`~synth.tasks.compose.Compose`
delegates here), run by :func:`synth.problem.load_problem` once every section is parsed.
"""

from __future__ import annotations

from ...errors import ProblemError
from ...filters.farrow import filter_sizes
from ...problem.guards import PointGrid, Size, array_bytes, largest, measured_sizes

__all__ = ["validate", "sizes"]


def validate(spec) -> None:
    """Every filter cutoff below the DSP's Nyquist frequency.

    * ``scheme[i].lowpass.cutoff_hz`` (a Butterworth ``q``) below ``fs / 2``;
    * ``digital.filter_cutoff_hz`` (``W_r = W_a``) below ``digital.fs_hz / 2``.

    Parameters
    ----------
    spec : ComposeSpec

    Raises
    ------
    synth.ProblemError
        Naming the key.
    """
    nyq = spec.fs_hz / 2
    for i, s in enumerate(spec.schemes):
        cut = s.lowpass.get("cutoff_hz")
        if cut is not None and not cut < nyq:
            raise ProblemError(f"expected a cutoff below fs/2 = {nyq:g} Hz, got {cut:g} Hz",
                               key=f"scheme[{i}].lowpass.cutoff_hz")
    dg = spec.digital
    if dg is not None and dg.filter_cutoff_hz is not None and not dg.filter_cutoff_hz < nyq:
        raise ProblemError(f"expected a cutoff below fs_hz/2 = {nyq:g} Hz, got "
                           f"{dg.filter_cutoff_hz:g} Hz", key="digital.filter_cutoff_hz")


def sizes(spec) -> list[Size]:
    """Per scheme: ``F(z, d)``'s grids, the learning filter's records and fit; the arrays of
    the measured points (and per scheme its points x ``d`` check, in chunks, and a learning
    filter fitted to them); the certificate's grid by scans and schemes; the simulated
    records.

    Parameters
    ----------
    spec : ComposeSpec
    """
    out = []
    n_scan, n_sch = len(spec.scan_hz), len(spec.schemes)
    for i, s in enumerate(spec.schemes):
        if s.vfd is not None:
            out += filter_sizes(s.vfd.filter, prefix=f"scheme[{i}].delay")
        le = s.learning
        if "record_samples" in le:
            out.append(Size(f"scheme[{i}].learning.record_samples",
                            array_bytes(le["record_samples"], 16, itemsize=8),
                            f"the learning experiment's records ({le['record_samples']} "
                            "samples)"))
            m = le["frequency_samples"]
            out.append(Size(largest({f"scheme[{i}].learning.frequency_samples": m,
                                     f"scheme[{i}].learning.taps": le["taps"]}),
                            array_bytes(m, le["taps"], 2),
                            f"the learning filter's fit ({m} frequencies x {le['taps']} "
                            "taps)"))
    grids = []
    for i, s in enumerate(spec.schemes):
        if s.vfd is not None:  # small_gain_all_d_measured: points x d, in chunks
            grids.append(PointGrid(f"scheme[{i}]'s eq. (21) on the measured points x the d "
                                   "grid", 4 * s.vfd.filter.s_d + 1, arrays=4,
                                   key=f"scheme[{i}].delay.s_d"))
        if s.learning.get("data") == "measurement":  # one fit to every member's points
            grids.append(PointGrid(f"scheme[{i}]'s learning filter fit on the measured "
                                   "points", s.learning["taps"], chunked=False, arrays=4,
                                   key=f"scheme[{i}].learning.taps"))
    out += measured_sizes(spec.plant, grids)
    g = spec.certificate["grid_points"]
    out.append(Size("certificate.grid_points", 8 * array_bytes(g, n_scan, n_sch),
                    f"the certificate grid ({g} frequencies x {n_scan} scans x {n_sch} "
                    "schemes)"))
    states = min(spec.certificate["pole_check_max_states"],
                 spec.fs_hz / min(spec.scan_hz) + 200)
    out.append(Size("certificate.pole_check_max_states", 4 * array_bytes(states, states),
                    f"the pole check's state matrix ({states:.6g} states)"))
    ev = spec.evaluation
    if ev:
        n = spec.fs_hz / min(spec.scan_hz)
        periods = ev["periods"] * max(s.periods for s in spec.schemes)
        out.append(Size(largest({"evaluation.periods": periods, "scan.scan_hz": n}),
                        array_bytes(n, periods, n_sch, 16, itemsize=8),
                        f"the simulated records ({periods} periods of {n:.6g} samples)"))
    return out
