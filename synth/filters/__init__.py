"""Filters shared by the design tasks (a task never imports another task's package).

* :mod:`synth.filters.fir_inverse` -- the least-squares FIR inverse of a frequency
  response (per element or joint), its window, and the window section parser.
"""
