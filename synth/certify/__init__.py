"""Certification: the checks of a certificate, on a verification grid and between its points.

A design is certified by checks (:class:`synth.result.Check`), each a quantity that must stay
below a bound.  A check evaluated on a grid says nothing between its points; so every
certificate is evaluated on a verification grid at least 8x denser than the design grid
(:data:`grid.DENSITY`), and where the check is a rational function of frequency it is
proven between the grid points as well: the grid maximum is refined by a local search (a
value the function really takes, ``Check.value``) and an upper bound over every cell of the
grid is derived and, where it is not tight enough, tightened by branch and bound
(``Check.bound_between_points`` above ``Check.grid_value``; ``Check.proven``).  A check on
measured data claims nothing between the measured points.

One entry point per kind of check (the module of each in parentheses):

grid check (``grid``)
    ``grid.check_from_values``, over a family ``grid.merge_members``: the worst value on a
    grid (z or s); ``proven = None``.
measured-data check (``measured_checks``, ``synth.harness.small_gain``)
    ``measured_checks.small_gain_on_data``, then ``grid.check_from_values``: the small gain
    of a plug-in loop on the measured points, exact over each point's uncertainty disc (z);
    nothing claimed between them.
z-domain rational continuum (``continuum``, ``splitting``)
    ``continuum.continuum_check``: between grid points on the unit circle (z), a product of
    moduli of rational factors (``factors=``), or any function with an upper bound on each
    interval (``upper_of=``, e.g. a plug-in loop's small gain from
    ``slope_bounds.small_gain_enclosure``; the same check as
    ``slope_bounds.bounded_continuum_check``).
z-domain fractional delay (``continuum_fd``, ``splitting``)
    ``continuum_fd.fd_continuum_check``: between grid points of ``(omega, d)`` (z),
    ``|F(e^{j omega}, d)| g(omega)`` over the band and every delay ``d``.
s-domain continuum (``continuum_s``, ``splitting``)
    ``continuum_s.imaginary_axis_check``: every ``omega >= 0`` of the imaginary axis (s), a
    sum of products of rational moduli -- the band, below it and the tail.
disc-enclosure branch and bound (``enclosure``, ``discs``, ``splitting``)
    ``enclosure.enclosure_check``: between grid points of a band (z or s), any function of
    rational blocks written with ``+ - * /``, ``abs`` and ``conj``, by disc arithmetic.

Modules (the small gain itself, ``small_gain(loop, omega)`` and ``rc_parts``, is
:mod:`synth.harness.small_gain`: every task's loop uses it):

* ``grid`` -- verification grids (``verification_grid``, ``verification_grid_log``,
  ``refine_count``, ``DENSITY``), ``check_from_values``, ``merge_members``.
* ``measured_checks`` -- ``small_gain_on_data`` and its result ``MeasuredSmallGain``.
* ``continuum`` -- ``continuum_check`` and its bounds (``rational_slope_bounds``,
  ``product_rise_bound``).
* ``continuum_fd`` -- ``fd_continuum_check`` and its bounds (``fd_rise_bounds``,
  ``fd_response``).
* ``continuum_s`` -- ``imaginary_axis_check`` and its bounds (``poly_disc_bounds``,
  ``cell_upper_bounds``, ``terms_response``).
* ``discs`` -- ``Disc`` (circular arithmetic) and the rational blocks ``ZBlock``, ``SBlock``,
  ``SumBlock``, enclosed in a disc per cell.
* ``enclosure`` -- ``Enclosure`` (values on a grid and a slope bound on each interval, with
  the combinator of sums, products and quotients) and ``enclosure_check``.
* ``slope_bounds`` -- ``state_space_slopes``, ``small_gain_enclosure`` and
  ``bounded_continuum_check``.
* ``splitting`` -- the one branch and bound: ``split_cells`` (the upper side: cells split
  until their bound is tight enough), ``grid_bounds`` (interval bounds as its ``bounds``)
  and ``refine_maximum`` (the lower side: the grid maximum refined by a bounded local
  search).  ``fd_continuum_check`` applies the same policy to two-dimensional cells.

Numeric tolerances and the policies of the branch and bound are module constants, each
with a comment (e.g. ``splitting.REFINE_XATOL``, ``continuum.FACTORS_RTOL``,
``continuum_s.TOLERANCE``, ``enclosure.DISC_MAX_CELLS``).
"""
