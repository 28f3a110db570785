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

from ..contract import Solution, Task, check_options
from . import certify as _certify
from . import design as _design
from . import evaluate as _evaluate
from . import export as _export
from . import inputs as _inputs
from . import plot as _plot
from . import setup as _setup
from . import spec as _spec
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

    def parse_spec(self, reader) -> VFDSpec:
        """The problem file's sections as a :class:`VFDSpec` (:func:`.spec.parse_spec`).

        Parameters
        ----------
        reader : synth.problem.reader.Reader
            The problem table.
        """
        return _spec.parse_spec(reader)

    def validate(self, spec: VFDSpec) -> None:
        """Every scan rate slow enough for the schemes' delay lines (:func:`.inputs.validate`).

        Parameters
        ----------
        spec : VFDSpec
        """
        _inputs.validate(spec)

    def sizes(self, spec: VFDSpec):
        """Memory estimates of the design and the records (:func:`.inputs.sizes`).

        Parameters
        ----------
        spec : VFDSpec
        """
        return _inputs.sizes(spec)

    def setup(self, spec: VFDSpec, **options) -> Setup:
        """The :class:`Setup` of ``spec`` with ``options`` applied (:func:`.setup.setup`).

        Parameters
        ----------
        spec : VFDSpec
        **options
            Each one of :data:`~synth.tasks.vfd.setup.OPTIONS`.
        """
        return _setup.setup(spec, **check_options(self, options))

    def design(self, setup: Setup, *, method: str = "cvxpy", solver: str = "CLARABEL",
               solver_options: dict | None = None) -> Solution:
        """The matrix ``G`` of ``F(z, d)`` (:func:`.design.design`).

        Parameters
        ----------
        setup : Setup
        method : {"cvxpy", "closed_form", "paper"}
        solver : str
            CVXPY solver (method ``"cvxpy"``).
        solver_options : dict or None
            Passed to :func:`synth.solve.solve`.
        """
        return _design.design(setup, method=method, solver=solver,
                              solver_options=solver_options)

    def certificate(self, setup: Setup, values: dict):
        """Eq. (21), (23) and the imposed bounds (:func:`.certify.certificate`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (``G``, ``n1``, the bounds it imposed).
        """
        return _certify.certificate(setup, values)

    def evaluate(self, setup: Setup, values: dict) -> tuple[dict, dict]:
        """The Table II sweep (:func:`.evaluate.evaluate`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (``G``).
        """
        return _evaluate.evaluate(setup, values)

    def plot(self, design, **kwargs):
        """The figure of a ``vfd`` design (:func:`.plot.plot`).

        Parameters
        ----------
        design : synth.result.Design
        **kwargs
            ``scan_hz``, ``figsize``, ``harmonics``, ``certificate`` of :func:`.plot.plot`.
        """
        return _plot.plot(design, **kwargs)

    def export_tables(self, setup: Setup, values: dict) -> tuple[dict, dict]:
        """Coefficient tables and their notes (:func:`.export.export_tables`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (plain JSON types).
        """
        return _export.export_tables(setup, values)

    def rc_chains(self, setup: Setup, values: dict, *, scan_hz: float | None = None,
                  n: int | None = None) -> dict:
        """The RC paths of FDFRC, LIFRC and RC (:func:`.export.rc_chains`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (``G``).
        scan_hz : float, optional
            Scan frequency in Hz (default: the first ``[evaluation] scan_hz``).
        n : int, optional
            Unused (no gain schedule in this task).
        """
        return _export.rc_chains(setup, values, scan_hz=scan_hz, n=n)
