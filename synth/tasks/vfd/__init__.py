"""Task ``vfd``: the LP FIR variable-fractional-delay filter of fractional RC (Li et al. [1]_).

The task is :class:`VFD`; its steps are the modules :mod:`.spec` (the problem file),
:mod:`.inputs` (whole-file checks, sizes), :mod:`.setup` (the loop every step shares),
:mod:`.design`, :mod:`.certify`, :mod:`.evaluate`, :mod:`.plot`, :mod:`.export` and
:mod:`.paper` (the README rows); :mod:`.schemes` holds the loop filters of RC, LIFRC and
FDFRC.  The filter ``F(z, d)`` itself is :mod:`synth.filters.farrow` (designs
:mod:`synth.filters.farrow_cvxpy`), the Lagrange filter :mod:`synth.filters.lagrange`.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

from ..contract import Task
from . import setup as _setup
from .setup import Setup
from .spec import VFDSpec

__all__ = ["VFD", "Setup", "VFDSpec"]


class VFD(Task):
    """Fractional RC with an LP FIR variable-fractional-delay filter (Li et al. [1]_).

    The design is the matrix ``G`` of ``F(z, d) = sum_n sum_k g(n, k) d^k z^-n`` (eq. 2-5)
    by weighted least squares (eq. 6-16); the evaluation compares PI, RC, LIFRC and FDFRC
    (Table I) on the plant of eq. (26): sensitivity (Fig. 6) and steady-state triangle
    tracking (Table II).  :meth:`setup` applies the options and builds the
    :class:`~synth.tasks.vfd.setup.Setup`; :meth:`design` solves for ``G``;
    :meth:`certificate` checks eq. (21) and (23) and the bounds stored in the values;
    :meth:`evaluate` runs the Table II sweep.

    Methods
    -------
    ``"cvxpy"`` (default)
        The WLS objective in the QR-reduced form (docs/design-notes.md), solved by Clarabel
        through :func:`synth.solve.solve`; the only method that takes ``max_gain``,
        ``small_gain_margin`` and ``objective = "minimax"``.
    ``"closed_form"``
        The same WLS optimum by QR of ``D`` and least squares.
    ``"paper"``
        Eq. (16) as printed, with explicit inverses (kept for comparison).

    Options
    -------
    :data:`~synth.tasks.vfd.setup.OPTIONS`, passed to :meth:`setup`; the first three
    override the ``[filter]`` keys of the problem file, the last two its ``[evaluation]``
    keys.

    ``max_gain`` (float) -- ``|F| <= max_gain`` on the verification grid.
    ``small_gain_margin`` (float) -- eq. (21) as a constraint with margin ``eps``.
    ``objective`` ({"wls", "minimax"}).
    ``simulate`` (bool) -- run the time simulations of the sweep (default: the problem file).
    ``scans`` (list of float) -- evaluate only these scan frequencies (Hz).

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable
       fractional delay filter", IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    >>> from synth.tasks import get_task
    >>> task = get_task("vfd")
    >>> task.NAME, task.METHODS, task.EVALUATION_KEYS
    ('vfd', ('cvxpy', 'closed_form', 'paper'), ('evaluation',))
    """

    NAME = "vfd"
    METHODS = ("cvxpy", "closed_form", "paper")
    OPTIONS = _setup.OPTIONS
    #: Read by ``evaluate`` only (the task contract): a batch shares one design and
    #: certificate among problem files that differ only here, e.g. a scan-rate sweep.
    EVALUATION_KEYS = ("evaluation",)

