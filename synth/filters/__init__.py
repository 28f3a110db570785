"""Filters shared by several design tasks, one module per filter.

- :mod:`synth.filters.thiran` -- the Thiran all-pass fractional delay (``thiran``,
  ``thiran_zpk``) and the split of a delay into ring buffer and all-pass (``delay_split``).
- :mod:`synth.filters.analog` -- the analog chain ``W_r G W_a`` of a continuous stage
  between its reconstruction and anti-aliasing filters (``analog_chain``, ``filter_tf``).
"""
