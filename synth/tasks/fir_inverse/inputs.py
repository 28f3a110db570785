"""Resource estimates of a ``fir_inverse`` problem (the optional contract ``sizes``),
called by :func:`synth.problem.load_problem` once every section is parsed."""

from __future__ import annotations

from ...problem.guards import Size, array_bytes, largest

__all__ = ["sizes"]


def sizes(spec) -> list[Size]:
    """The ETFE grid, the fit's matrices, the experiment records and the evaluation.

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
    n = spec.fs_hz / ev.triangle_hz
    out.append(Size(largest({"evaluation.periods": ev.periods, "evaluation.triangle_hz": n}),
                    array_bytes(n, ev.periods, ch, 16, itemsize=8),
                    f"the simulated records ({ev.periods} periods of {n:.6g} samples)"))
    return out
