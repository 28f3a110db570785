"""Digital filters the design tasks share (a task never imports another task's package).

Modules
-------
:mod:`synth.filters.lagrange`
    Lagrange fractional-delay FIR taps ``L(z, d)`` and their Farrow matrix.
:mod:`synth.filters.farrow`
    The LP FIR variable-fractional-delay (Farrow) filter ``F(z, d)``: its specification,
    grids, responses and weighted-least-squares designs (closed form, eq. 16 as printed).
:mod:`synth.filters.farrow_cvxpy`
    The same design in CVXPY: WLS or minimax, with ``|F| <= b(omega)`` by active-set
    refinement.
"""
