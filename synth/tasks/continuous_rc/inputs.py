"""Whole-file cross-checks and resource estimates of a ``continuous_rc`` problem.

The optional contract functions :func:`validate` and :func:`sizes`, called by
:func:`synth.problem.load_problem` once every section is parsed -- ``[evaluation]``
included when the run will not evaluate (``--no-evaluate``).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from ...errors import ProblemError
from ...problem.guards import Size, array_bytes, largest, measured_sizes

__all__ = ["validate", "sizes", "TRIANGLE_HARMONIC"]

#: The first harmonic of a triangle above its fundamental (a triangle has odd ones only):
#: the sampling rate must hold it below Nyquist.
TRIANGLE_HARMONIC = 3


def validate(spec) -> None:
    """Cross-checks of ``[evaluation]`` against ``[rc]``, ``[delay]`` and itself (Eielsen et
    al. [1]_).

    * a digital implementation (Sec. 5.2) samples ``Q(s)``: ``fs_hz / 2 > rc.q_cutoff_hz``;
    * every scan (``evaluation.scan_hz``, ``evaluation.extra[].scan_hz``) keeps its third
      harmonic below Nyquist: ``3 scan_hz < fs_hz / 2``;
    * ``duration_s`` holds the steady-state window plus one period of the slowest scan.

    Parameters
    ----------
    spec : CRCSpec

    Raises
    ------
    synth.ProblemError
        Naming the key (``evaluation.fs_hz``, ``evaluation.duration_s``).
    """
    ev = spec.evaluation
    if ev is None:
        return
    fs, nyq = ev["fs_hz"], ev["fs_hz"] / 2
    if ev["implementation"] == "digital" and not nyq > spec.q_cutoff_hz:
        raise ProblemError(f"a digital implementation samples Q(s): expected fs_hz / 2 above "
                           f"rc.q_cutoff_hz = {spec.q_cutoff_hz:g} Hz, got fs_hz = {fs:g} Hz",
                           key="evaluation.fs_hz")
    scans = list(ev["scan_hz"]) + [x["scan_hz"] for x in ev["extra"]]
    bad = [f for f in scans if not TRIANGLE_HARMONIC * f < nyq]
    if bad:  # name the scan list when the rate is that of the seed's implementation
        key = ("evaluation.scan_hz" if any(f in ev["scan_hz"] for f in bad)
               and TRIANGLE_HARMONIC * min(ev["scan_hz"]) < nyq else "evaluation.fs_hz")
        raise ProblemError(f"expected fs_hz / 2 = {nyq:g} Hz above the {TRIANGLE_HARMONIC}rd "
                           f"harmonic of every scan, got scans {bad} Hz", key=key)
    need = (ev["window_periods"] + 1) / min(scans)
    if ev["duration_s"] < need:
        raise ProblemError(f"expected at least window_periods + 1 = {ev['window_periods'] + 1} "
                           f"periods of the slowest scan ({min(scans):g} Hz), {need:g} s, got "
                           f"{ev['duration_s']:g} s", key="evaluation.duration_s")


def sizes(spec) -> list[Size]:
    """:class:`~synth.problem.guards.Size` estimates: the J_C grid, the design and verification
    grids of eq. (22) by the k_T / omega_T grids, the arrays of the measured points (J_C, the
    winding count and the ``_measured`` checks evaluate one law at a time on them) and the
    simulated records.

    Parameters
    ----------
    spec : CRCSpec
    """
    g0, g1 = spec.tuning_grid
    out = [Size(largest({"tuning.grid": g0 * g1, "tuning.l2_points": spec.l2_points}),
                array_bytes(g0, g1, spec.l2_points),
                f"the J_C grid ({g0} x {g1} gains x {spec.l2_points} frequencies)")]
    nv = 8 * spec.design_points
    sweeps = 1 + len(spec.q_cutoff_sweep_hz)
    out.append(Size(largest({"rc.design_points": nv, "rc.k_T_grid": spec.k_T_grid,
                             "rc.omega_T_grid": spec.omega_T_grid,
                             "rc.q_cutoff_sweep_hz": sweeps}),
                    4 * array_bytes(nv, spec.k_T_grid + spec.omega_T_grid + sweeps),
                    f"the eq. (22) grids ({nv} verification frequencies x {spec.k_T_grid} "
                    f"k_T + {spec.omega_T_grid} omega_T + {sweeps} Q)"))
    out += measured_sizes(spec.plant, point_arrays=16)  # J_C, rhp_count, the _measured checks
    ev = spec.evaluation
    if ev is not None:
        n = ev["duration_s"] * ev["fs_hz"]
        scans = len(ev["scan_hz"]) + len(ev["extra"])
        out.append(Size(largest({"evaluation.duration_s": ev["duration_s"] * 1e5,
                                 "evaluation.fs_hz": ev["fs_hz"]}),
                        array_bytes(n, 16, itemsize=8),
                        f"the simulated records ({n:.6g} samples per scan, {scans} scans)"))
        if ev["implementation"] == "analog":
            out.append(Size("evaluation.bbd_stages", array_bytes(ev["bbd_stages"], 64),
                            f"the bucket-brigade delay line ({ev['bbd_stages']} stages)"))
    return out
