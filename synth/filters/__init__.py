"""Filters shared by the design tasks (a task never imports another task's package).

* :mod:`~synth.filters.lowpass` -- the zero-phase low-pass ``q``: the
  ``(a z^-1 + b + a z)^i`` family of Li et al. (T-ASE 2015) and the general symmetric FIR,
  their taps, responses and cutoffs.
* :mod:`~synth.filters.fir_inverse` -- the least-squares FIR inverse of a frequency
  response (per element), its window, and the window section parser;
  :mod:`~synth.filters.fir_inverse_joint` -- the joint fit of the product response.
"""
