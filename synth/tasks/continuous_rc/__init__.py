"""Task ``continuous_rc``: low-order continuous-time robust plug-in RC (Eielsen et al. [1]_).

Steps:

1. the damping and tracking law (I or PI with two low-pass filters, eq. 17-19)
   tuned by ``min J_C = ||1 - |T-bar|||_2`` (eq. 20) -- exhaustive grid (Fig. 9)
   refined by Nelder-Mead (not convex: the same in every method);
2. ``Q`` (Butterworth, order ``n_r``, ``omega_Q``) and ``W_T`` (Butterworth,
   DC gain ``1/k_T``, cutoff ``omega_T``), ``R = W_T^-1 Q`` (eq. 11), minimising
   ``J_T`` (eq. 22) with ``w_T = |S-bar w_G|`` (eq. 16);
3. beyond the seed, a richer ``R(s)`` (free numerator over the poles of ``Q``);
4. the delay offset ``delta*`` (Sec. 4.2.2, Table 4);
5. the digital implementation at ``fs`` on the shared harness (Sec. 5, Table 5)
   and the BBD clock of the analog one (eq. 27).

Methods
-------
``"cvxpy"``
    Inner problem of step 2 (fixed ``omega_T``) as an SOCP epigraph (DPP, built
    once, Clarabel by default) through :func:`synth.solve.solve`; outer 1-D search.
``"closed_form"``
    The exhaustive ``(k_T, omega_T)`` grid of Fig. 11, refined by Brent.

Contract
--------
:class:`ContinuousRC`: ``setup(spec)`` (no options) gives the grids
(:class:`~.setup.Setup`); ``design(setup, method=, solver=, solver_options=)`` runs steps
1-4 (message "the J_T fit (eq. 22) found no solution" when step 2 fails);
``certificate(setup, values)``; ``evaluate(setup, values)`` runs step 5 (needs
``[evaluation]``); ``export_tables`` and ``rc_chains`` (:mod:`.export`).

Layout: :mod:`.spec` (the problem file), :mod:`.inputs` (cross-checks, sizes),
:mod:`.setup`, :mod:`.design`, :mod:`.certify`, :mod:`.evaluate`, :mod:`.plot`,
:mod:`.export`, :mod:`.paper` (README rows); the domain modules :mod:`.damping` (the law
and J_C), :mod:`.grids` (the grids of eq. 22), :mod:`.rcfit` and :mod:`.jt_active` (the
W_T fit and the rich R), :mod:`.rational` (the certificate's rational forms), :mod:`.delay`
(delta*, the BBD clock), :mod:`.digital` (the sampled implementation), :mod:`.measured`
and :mod:`.datagrid` (measured stages).  The shared filters are in :mod:`synth.filters`.

Certificate
-----------
``damping_stability``, ``damping_robust_stability`` (eq. 21), ``rc_stability``
(eq. 10), ``rc_robust_stability`` (eq. 14), and ``rich_rc_robust_stability``, on
a log grid 8x denser than the design grid, the frequency checks proven over every
``omega >= 0`` (:func:`synth.certify.continuum_s.imaginary_axis_check` on the rational
forms of :mod:`.rational`).

Measured stages
---------------
A ``[plant.measured]`` table adds the same checks on the measured points, named
``<check>_measured`` (worst over each uncertainty disc), and ``damping_nyquist_measured``
(the winding count that stands in for the pole check on data; not a proof between
points) -- :mod:`.measured`.  A plant given only by its measurement (``kind = "frd"``,
continuous) is designed on its measured points (J_C of eq. 20, the J_T fit of eq. 22)
and certified on them; the time simulation, which needs a model, runs on a rational fit
of the data made once in ``setup`` and reported as ``evaluation["model_fit"]``
(:func:`.setup.simulation_model`).  A family of measurements beside the model (``files =
[...]``): J_C is the worst over the model and the members, the J_T fit has a constraint per
member and point (worst over each disc), and each ``_measured`` check is the worst member's
with every member's margin (:func:`synth.certify.grid.merge_members`).  A family known
only by its data (``[plant] kind = "frd"``, ``files = [...]``): the same without the model
-- J_C the worst over the members, the design grid and the simulation's model fit the
nominal member's (:func:`.datagrid.nominal_measurement`).
docs/tasks/continuous_rc.md, "From measurements" and "Families of measurements".

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from types import MappingProxyType

from ..contract import Task
from .digital import tustin
from .setup import Setup
from .spec import CRCSpec

__all__ = ["ContinuousRC", "CRCSpec", "Setup", "tustin"]


class ContinuousRC(Task):
    """Low-order continuous-time robust plug-in RC of a continuous stage (Eielsen et al.).

    Eielsen, Gravdahl, Leang [1]_: the damping and tracking law tuned by ``J_C`` (eq. 20),
    ``Q`` and ``W_T`` (eq. 11) fitted by ``J_T`` (eq. 22), a richer ``R(s)``, the delay
    offset ``delta*`` (Sec. 4.2.2), and the digital (or analog, BBD) implementation
    simulated (Sec. 5, Table 5); certified by eq. (10), (14), (21) over every
    ``omega >= 0`` and on measured points.  The steps are in the package docstring.

    Methods
    -------
    ``"cvxpy"``
        The inner problem of the ``W_T`` fit (fixed ``omega_T``) as an SOCP epigraph
        through :func:`synth.solve.solve`; outer 1-D search.
    ``"closed_form"``
        The exhaustive ``(k_T, omega_T)`` grid of Fig. 11, refined by Brent.

    Options
    -------
    None.

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
       repetitive control: application in nanopositioning" (docs/references.md).
    """

    NAME = "continuous_rc"
    METHODS = ("cvxpy", "closed_form")
    OPTIONS = MappingProxyType({})

