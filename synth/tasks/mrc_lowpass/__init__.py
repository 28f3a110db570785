"""Task ``mrc_lowpass``: modified repetitive control with a cutoff-maximised low-pass q(z).

Li, Gu, Yang, Zhu [1]_: the design is eq. (21), maximise the cutoff of
``q = (a z^-1 + b + a z)^i`` (eq. 10) under the stability bound (12), the robust-stability
bound (18) and a roll-off, for ``i = 1..i_max``; beyond the paper, a general zero-phase FIR
of length ``2M + 1`` under the same bounds.  Evaluation: PI, CRC and MRC tracking triangles
with hysteresis and ambient noise (Table I, Fig. 11) and recovering from impulses (Fig. 12).

The modules: :mod:`.spec` (the problem file), :mod:`.inputs` (cross-checks, sizes),
:mod:`.setup` (PI baseline loop and its stability check, ``P_ZPET``), :mod:`.design`
(eq. 21), :mod:`.certify` (eq. 12, 18, roll-off, closed-loop poles), :mod:`.evaluate`
(Table I, Fig. 11, Fig. 12), :mod:`.plot`, :mod:`.export`; the domain modules
:mod:`.bounds` (``L_s``, ``R``, the measured bounds), :mod:`.family` (the family's LP),
:mod:`.fir_search` (the general FIR's bisection), :mod:`.slack` and :mod:`.pruned` (its
probes), :mod:`.continuum` (eq. 12 and 18 between grid points).  The filters themselves are
:mod:`synth.filters.lowpass`.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

from types import MappingProxyType

from ..contract import Task
from .setup import Setup
from .spec import MRCSpec

__all__ = ["MRCLowpass", "MRCSpec", "Setup"]


class MRCLowpass(Task):
    """Modified repetitive control with a cutoff-maximised zero-phase low-pass ``q(z)``.

    The low-pass ``q = (a z^-1 + b + a z)^i`` of Li et al. [1]_ eq. (10) with the largest
    cutoff under the stability bound (12), the robust-stability bound (18) and a roll-off
    (eq. 21), for ``i = 1..i_max``, and a general zero-phase FIR of length ``2M + 1`` under
    the same bounds; the certificate checks eq. (12), (18) and the roll-off on a grid 8x
    denser (proven between its points) and the closed-loop poles; the evaluation simulates
    PI, CRC and MRC (Table I, Fig. 11, Fig. 12).

    Methods
    -------
    ``"cvxpy"``
        One LP in ``a`` per ``i`` (Clarabel by default), through :func:`synth.solve.solve`.
    ``"closed_form"``
        The LP's solution as an interval end,
        ``a = max_omega (1 - B^{1/i})/(2(1 - cos omega))``.

    In both methods the general FIR is found by bisection on its cutoff, each step a
    largest-slack LP (:mod:`.slack`: never a feasibility LP at the edge of feasibility; it
    has no closed form).

    Options
    -------
    ``fir`` (bool, default True) -- also design the general FIR (``fir=False`` skips its
    bisection; ``design.fir`` then holds ``taps = None`` and ``status = "skipped"``).
    ``synthesize(..., evaluate=False)`` skips the simulations.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE T-ASE, 2015.

    Examples
    --------
    >>> from synth.tasks import get_task
    >>> task = get_task("mrc_lowpass")
    >>> type(task).__name__, task.METHODS, task.provides("rc_chains")
    ('MRCLowpass', ('cvxpy', 'closed_form'), True)
    """

    NAME = "mrc_lowpass"
    METHODS = ("cvxpy", "closed_form")
    OPTIONS = MappingProxyType({
        "fir": "also design the general zero-phase FIR of length 2M + 1 (default True; "
               "False skips its bisection)"})

