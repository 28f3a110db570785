"""Measured stages: frequency-response data as plants, their files and uncertainty discs.

* :mod:`.response` -- :class:`MeasuredResponse`, the plant interface
  (:mod:`synth.plant`) on measured data, known only at its measured frequencies;
* :mod:`.readers` -- the data files of ``kind = "frd"`` (CSV, ``.npz``, ``.mat``) and
  ``kind = "records"`` plant tables, and the radius convention (:mod:`.csvfile` and
  :mod:`.matfile` read the CSV and MATLAB files, :mod:`.hdf5mat` MATLAB v7.3);
* :mod:`.identify` -- the Welch ETFE and coherence of records (shared with task
  ``fir_inverse``);
* :mod:`.uncertainty` -- what a certificate may conclude on the disc around each point.
* :mod:`.closed_loop` -- the plant recovered from a measured closed loop ``T``.

Examples
--------
>>> m = MeasuredResponse([10.0, 20.0], [1.0, 0.5j], radius=[0.1, 0.1])
>>> m.fs_hz is None, m.shape, float(worst_affine(1.0, 1.0, m.H[0], m.radius[0]))
(True, (1, 1), 2.1)
"""

from .identify import Estimate, IllConditionedWarning, check_records, etfe, inverse
from .readers import frd_from_arrays, read_frd, read_records, records_response
from .response import MeasuredResponse, check_measurement
from .uncertainty import coherence_radius, loop_discs, mobius_disc, worst_affine

__all__ = ["Estimate", "IllConditionedWarning", "MeasuredResponse", "check_measurement",
           "check_records", "coherence_radius", "etfe", "frd_from_arrays", "inverse",
           "loop_discs", "mobius_disc", "read_frd", "read_records", "records_response",
           "worst_affine"]
