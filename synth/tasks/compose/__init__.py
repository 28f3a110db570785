"""Task ``compose``: plug-in RC loops assembled from the parts of every seed.

The task is :class:`Compose`; its steps live in :mod:`.spec` (the problem file),
:mod:`.inputs` (cross-checks and sizes), :mod:`.setup`, :mod:`.design` (with the parts of
:mod:`.components`, :mod:`.fractional` and the loops of :mod:`.loops`), :mod:`.certify`,
:mod:`.evaluate`, :mod:`.plot` and :mod:`.export`.
"""

from __future__ import annotations

from types import MappingProxyType

from ..contract import Task
from .fractional import CombinedDelaySpec
from .loops import compositions
from .setup import Setup
from .spec import ComposeSpec, SchemeSpec

__all__ = ["Compose", "Setup", "ComposeSpec", "SchemeSpec", "CombinedDelaySpec",
           "compositions"]


class Compose(Task):
    """Plug-in RC loops assembled from the parts of every seed, certified as one loop.

    A problem names the stage (plant -- discrete, or Eielsen et al. [3]_'s continuous
    stage with its ``[digital]`` implementation, :mod:`.digital` -- and PI) and one or more
    ``[[scheme]]`` combinations of an internal model (``rc``, ``mrc``), a fractional-delay
    part (``round``, ``lagrange``, ``vfd``, ``thiran``), a low-pass (``none``, ``family``,
    ``fir``, ``butterworth``) and a learning filter (``zpetc``, ``fir_inverse``) -- see
    :mod:`.spec`, :mod:`.components` and :mod:`.loops`.  Each is certified by the
    small-gain condition of the combined loop on a verification grid 8x denser than any
    design grid (4x in ``d`` where F(z,d) is involved) and by its closed-loop poles where
    the state dimension allows (:mod:`.certify`), then simulated on the harness
    (:mod:`.evaluate`).

    Methods
    -------
    ``"cvxpy"``
        F(z,d) with ``design = "combined"`` is the CVXPY program of
        :func:`.fractional.design_combined`, the FIR-inverse fit Omidbeike et al. [4]_'s
        least squares in CVXPY (both through :func:`synth.solve.solve`).
    ``"closed_form"``
        The FIR fit by QR / Cholesky; the constrained F(z,d) has no closed form, so this
        method accepts only schemes without a combined F(z,d) (a ProblemError names the
        key).  ``design = "wls"`` is Li et al. [1]_ eq. (16) by QR in both methods.

    Status: the worst status of the solves the design ran (:data:`synth.result.STATUSES`);
    a scheme whose F(z,d) or FIR fit has no solution keeps ``None`` for it in the values,
    the message names the scheme and what to relax, and the certificate holds the checks
    that can still be made (the baseline, the other schemes).

    Options
    -------
    None.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable
       fractional delay filter", IEEE/ASME Trans. Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE T-ASE, 2015.
    .. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
       repetitive control: application in nanopositioning".
    .. [4] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable
       model-less feedforward control of a monolithic nanopositioning stage with FIR
       filter inversion".

    Examples
    --------
    >>> from synth.tasks import get_task
    >>> task = get_task("compose")
    >>> task.NAME, task.METHODS, task.provides("rc_chains")
    ('compose', ('cvxpy', 'closed_form'), True)
    """

    NAME = "compose"
    METHODS = ("cvxpy", "closed_form")
    OPTIONS = MappingProxyType({})

