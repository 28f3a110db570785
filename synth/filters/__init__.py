"""Digital filters the design tasks share (a task never imports another task's package).

Modules
-------
:mod:`synth.filters.lowpass`
    The zero-phase low-pass ``q``: the ``(a z^-1 + b + a z)^i`` family of Li et al.
    (T-ASE 2015) and the general symmetric FIR, their taps, responses and cutoffs.
:mod:`synth.filters.fir_inverse`
    The least-squares FIR inverse of a frequency response (per element), its window, and
    the window section parser.
:mod:`synth.filters.fir_inverse_joint`
    The joint fit of the product response.
:mod:`synth.filters.lagrange`
    Lagrange fractional-delay FIR taps ``L(z, d)`` and their Farrow matrix.
:mod:`synth.filters.farrow`
    The LP FIR variable-fractional-delay (Farrow) filter ``F(z, d)``: its specification,
    grids, responses and weighted-least-squares designs (closed form, eq. 16 as printed).
:mod:`synth.filters.farrow_cvxpy`
    The same design in CVXPY: WLS or minimax, with ``|F| <= b(omega)`` by active-set
    refinement.
:mod:`synth.filters.thiran`
    The Thiran all-pass fractional delay (``thiran``, ``thiran_zpk``) and the split of a
    delay into ring buffer and all-pass (``delay_split``).
:mod:`synth.filters.analog`
    The analog chain ``W_r G W_a`` of a continuous stage between its reconstruction and
    anti-aliasing filters (``analog_chain``, ``filter_tf``).
"""
