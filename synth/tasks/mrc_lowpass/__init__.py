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
from . import certify as _certify
from . import design as _design
from . import evaluate as _evaluate
from . import export as _export
from . import inputs as _inputs
from . import plot as _plot
from . import setup as _setup
from .setup import Setup
from .spec import MRCSpec, parse_spec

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

    def parse_spec(self, reader) -> MRCSpec:
        """The problem file's sections as an :class:`MRCSpec` (:func:`.spec.parse_spec`).

        Parameters
        ----------
        reader : synth.problem.reader.Reader
            The problem table.
        """
        return parse_spec(reader)

    def validate(self, spec) -> None:
        """The triangles' harmonics below Nyquist (:func:`.inputs.validate`).

        Parameters
        ----------
        spec : MRCSpec
        """
        _inputs.validate(spec)

    def sizes(self, spec):
        """Memory estimates of the grids and the records (:func:`.inputs.sizes`).

        Parameters
        ----------
        spec : MRCSpec
        """
        return _inputs.sizes(spec)

    def setup(self, spec, **options) -> Setup:
        """The PI loop, ``P_ZPET`` and the measured bounds (:func:`.setup.setup`).

        Parameters
        ----------
        spec : MRCSpec
        **options
            ``fir`` (bool): also design the general FIR.
        """
        return _setup.setup(spec, **options)

    def design(self, setup, *, method, solver, solver_options):
        """The family optimum of eq. (21) and the general FIR (:func:`.design.design`).

        Parameters
        ----------
        setup : Setup
        method : {"cvxpy", "closed_form"}
        solver : str
            CVXPY solver (the FIR search uses it with either method).
        solver_options : dict or None
            Passed to :func:`synth.solve.solve`.
        """
        return _design.design(setup, method=method, solver=solver,
                              solver_options=solver_options)

    def certificate(self, setup, values):
        """Eq. (12), (18), the roll-off and the poles (:func:`.certify.certificate`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (``a``, ``i``, ``q_taps``, ``fir``).
        """
        return _certify.certificate(setup, values)

    def evaluate(self, setup, values):
        """Tracking, error spectrum and impulse recovery (:func:`.evaluate.evaluate`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values.
        """
        return _evaluate.evaluate(setup, values)

    def plot(self, design, **kwargs):
        """The figure of an ``mrc_lowpass`` design (:func:`.plot.plot`).

        Parameters
        ----------
        design : synth.result.Design
        **kwargs
            ``figsize``, ``harmonics``, ``certificate`` of :func:`.plot.plot`.
        """
        return _plot.plot(design, **kwargs)

    def export_tables(self, setup, values):
        """Coefficient tables and their notes (:func:`.export.export_tables`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (plain JSON types).
        """
        return _export.export_tables(setup, values)

    def rc_chains(self, setup, values, *, scan_hz=None, n=None):
        """The RC paths of MRC and CRC (:func:`.export.rc_chains`).

        Parameters
        ----------
        setup : Setup
        values : dict
            The design's values (plain JSON types).
        scan_hz : float, optional
            Scan frequency in Hz (default: the first ``[evaluation] scan_hz``).
        n : int, optional
            Samples of the ``beta`` schedule (default: the final ``beta``).
        """
        return _export.rc_chains(setup, values, scan_hz=scan_hz, n=n)
