"""The certificate of task ``fir_inverse``: the stored taps judged on the true plant.

:func:`certificate` judges ``values`` on the *true* stand-in (:mod:`.metrics`,
:mod:`.continuum`), from the JSON values alone, and -- where the problem has a
measurement (``[plant] kind = "frd"`` / ``"records"``, or ``[plant.measured]``) -- on
the measured points (the ``*_measured`` checks, worst over each uncertainty disc).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...certify.grid import check_from_values, merge_members
from ...result import Certificate, Check
from .continuum import continuum_checks
from .metrics import measured_metrics, verification_metrics
from .setup import Setup
from .spec import FIRSpec

__all__ = ["certificate"]


def certificate(st: Setup, values: dict) -> Certificate:
    """The checks of a feedforward inverse, on the true plant, on a grid 8x the fit grid.

    * ``small_gain_band`` -- ``max_band s_max(I - G F z^q) < 1``: the convergence
      condition of plug-in RC / ILC that uses ``F`` as its learning filter ([1]_
      Sec. I, its refs. [16, 17]); also bounds every element of the product error.
    * ``diag_error_db`` -- worst ``|20 log10 |(G F z^q)_ii||`` over the band below
      ``evaluation.diag_tolerance_db`` ([1]_ Fig. 4: unity diagonal).
    * ``residual_coupling_db`` -- largest ``20 log10 |(G F)_ij| / |G_ij|`` at the first
      resonance below ``-evaluation.min_reduction_db`` (Sec. V-B: 50-100 dB reduction).

    These three need the stand-in (they are skipped for a measured ``[plant]``).  With a
    measurement, the same conditions on the measured points: ``small_gain_band_measured``,
    ``diag_error_db_measured`` and ``residual_coupling_db_measured``
    (:func:`_measured_checks`), beside them.

    Only ``values["taps"]`` and ``values["delay"]`` are read; without taps (a failed
    fit) there is nothing to check.  An FIR filter is BIBO-stable by construction, so no
    stability check is needed.

    Parameters
    ----------
    st : Setup
    values : dict
        The design's values (``taps``, ``delay``).
    """
    if values.get("taps") is None:
        return Certificate(())
    spec = st.spec
    checks = () if spec.plant is None else _model_checks(spec, values)
    if spec.measurements:  # a family: each check the worst member's, every member listed
        checks += tuple(merge_members([_measured_checks(spec, values, m)
                                       for m in spec.measurements],
                                      [m.source for m in spec.measurements]))
    return Certificate(checks)


def _model_checks(spec: FIRSpec, values: dict) -> tuple:
    """The three checks on the stand-in, on the verification grid; the two band checks
    also proven between its points (:mod:`.continuum`) when the plant offers its modal
    polynomials (``plant.model``), sampled otherwise."""
    ev = spec.evaluation
    met = verification_metrics(spec, values["taps"], values["delay"])
    n_grid = met["grid_points"]
    worst_pair = min(met["reduction_db_pairs"], key=met["reduction_db_pairs"].get)
    model = getattr(spec.plant, "model", None)
    band = f"[{ev.band_hz[0]:g}, {ev.band_hz[1]:g}] Hz"
    if model is not None:  # the modal polynomials: proven between the grid points
        checks = continuum_checks(model, values["taps"], values["delay"],
                                  np.linspace(0.0, np.pi, n_grid), ev.band_hz,
                                  ev.diag_tolerance_db)
    else:  # a plant that offers its frequency response only: sampled
        checks = (
            Check("small_gain_band", met["product_error_max_band"], 1.0,
                  met["product_error_max_frequency_hz"], n_grid,
                  f"max over {band} of s_max(I - G F z^q) on the true plant (RC/ILC learning "
                  "filter convergence, seed 004 refs. [16, 17])"),
            Check("diag_error_db", met["diag_error_db"], ev.diag_tolerance_db,
                  met["diag_error_frequency_hz"], n_grid,
                  f"worst |20 log10 |(G F z^q)_ii|| over {band} (seed 004 Fig. 4)"))
    checks = checks + (
        Check("residual_coupling_db", -met["cross_coupling_reduction_db"], -ev.min_reduction_db,
              met["first_resonance_hz"], len(met["reduction_db_pairs"]),
              "largest 20 log10 |(G F)_ij|/|G_ij| over off-diagonal pairs at the first "
              f"resonance (located on a {n_grid}-point grid; seed 004 Sec. V-B)",
              where={"pair": worst_pair}),
    )
    return checks


def _measured_checks(spec: FIRSpec, values: dict, m) -> tuple:
    """The model checks' conditions on the points of the measurement ``m`` (``*_measured``).

    Evaluated at the measured frequencies inside ``evaluation.band_hz`` only, at the
    worst plant of each uncertainty disc where radii are given (:func:`measured_metrics`);
    each check's ``where`` reports the measured band, the largest gap between measured
    points and the points used.  Nothing is claimed between the measured points.
    """
    ev = spec.evaluation
    met = measured_metrics(m, values["taps"], values["delay"], ev.band_hz, spec.outputs,
                           spec.inputs)
    arr = met.pop("_arrays")
    lo, hi = m.band_hz
    band = f"[{ev.band_hz[0]:g}, {ev.band_hz[1]:g}] Hz"
    covered = max(lo, ev.band_hz[0]), min(hi, ev.band_hz[1])
    disc = (" at the worst plant of each uncertainty disc (radius from the data)"
            if met["discs"] else " (no radii: the data taken as exact)")
    claim = (f"; on the {met['points_in_band']} measured points in {band} only "
             f"(measured {lo:g} to {hi:g} Hz, largest gap {m.largest_gap_hz:g} Hz: nothing "
             "is claimed between the points")
    if covered != tuple(ev.band_hz):
        claim += f", nor in the part of {band} outside {covered[0]:g} to {covered[1]:g} Hz"
    claim += ")"
    where = {"band_hz": [lo, hi], "largest_gap_hz": m.largest_gap_hz,
             "points": met["points_in_band"], "source": m.source}

    def check(name, vals, bound, freqs, description, **extra):
        c = check_from_values(name, vals, bound=bound, frequency_hz=freqs,
                              description=description + disc + claim)
        return dataclasses.replace(c, where={**where, **extra})

    worst_pair = min(met["reduction_db_pairs_worst"], key=met["reduction_db_pairs_worst"].get)
    return (
        check("small_gain_band_measured", arr["product_error_worst"], 1.0, arr["frequency_hz"],
              "s_max(I - G F z^q) on the measured response (bounded by s_max(I - G_hat F "
              "z^q) + r s_max(F) over the disc)"),
        check("diag_error_db_measured", arr["diag_error_db_worst"].max(axis=1),
              ev.diag_tolerance_db, arr["frequency_hz"],
              "worst |20 log10 |(G F z^q)_ii|| on the measured response (seed 004 Fig. 4)"),
        check("residual_coupling_db_measured", [-met["cross_coupling_reduction_db_worst"]],
              -ev.min_reduction_db, [met["first_resonance_hz"]],
              "largest 20 log10 |(G F)_ij|/|G_ij| over off-diagonal pairs at the first "
              "resonance of the measured response (seed 004 Sec. V-B)", pair=worst_pair),
    )
