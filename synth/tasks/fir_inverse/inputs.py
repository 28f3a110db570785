"""Resource estimates of a ``fir_inverse`` problem (the optional contract ``sizes``),
called by :func:`synth.problem.load_problem` once every section is parsed."""

from __future__ import annotations

from ...problem.guards import PointGrid, Size, array_bytes, largest, measured_sizes

__all__ = ["sizes"]


def sizes(spec) -> list[Size]:
    """The ETFE grid, the fit's matrices, the arrays of the measured points (the fit of a
    measured estimate, the ``_measured`` checks), the experiment records and the evaluation.

    Parameters
    ----------
    spec : FIRSpec
    """
    ch = max(len(spec.outputs), 1) * max(len(spec.inputs), 1)
    idn, filt, ev = spec.identification, spec.filter, spec.evaluation
    m = idn.frequency_samples
    out = [Size(largest({"identification.frequency_samples": m, "filter.taps": filt.taps}),
                array_bytes(m, filt.taps, ch, 2),
                f"the fit's matrices ({m} frequencies x {filt.taps} taps x {ch} channels)")]
    if idn.record_s is not None:
        n = idn.record_s * spec.fs_hz
        out.append(Size("identification.record_s", array_bytes(n, ch, 8, itemsize=8),
                        f"the experiment records ({n:.6g} samples x {ch} channels)"))
    members = tuple(getattr(spec, "measurements", ()) or ())
    if members:  # the fit (source = "measured") and the _measured checks on the points
        grids = [PointGrid("the FIR's exponentials on the measured points", filt.taps,
                           chunked=False, arrays=2, key="filter.taps")]
        if idn.source == "measured":  # as the ETFE grid's fit, on the measured points
            grids.append(PointGrid(f"the fit's matrices on the measured points ({ch} "
                                   "channels x 2)", filt.taps * ch * 2, chunked=False,
                                   arrays=1, key="filter.taps"))
        out += measured_sizes(members, grids, point_arrays=4 * ch)
    n = spec.fs_hz / ev.triangle_hz
    out.append(Size(largest({"evaluation.periods": ev.periods, "evaluation.triangle_hz": n}),
                    array_bytes(n, ev.periods, ch, 16, itemsize=8),
                    f"the simulated records ({ev.periods} periods of {n:.6g} samples)"))
    return out
