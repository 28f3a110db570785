"""Seed 000's WLS F(z,d) (eq. 6-16) taken from the ``vfd`` task (no second copy here)."""

from __future__ import annotations

from ...errors import ProblemError

__all__ = ["paper_wls"]

_DESIRED = {"one": "unity", "cos2": "q", "zero": "zero"}


def paper_wls(v):
    """``G`` of seed 000 eq. (6)-(16) for the lengths, grids and bands of ``v``.

    Solved by the ``vfd`` task's numerically sound closed form (QR of ``D``, least squares;
    :func:`synth.tasks.vfd.wls.g_closed_form`).

    Parameters
    ----------
    v : synth.tasks.compose.spec.VFDSpec
    """
    try:
        from ..vfd.spec import FilterSpec
        from ..vfd.wls import g_closed_form
    except ImportError:
        raise ProblemError("delay.design = 'wls' needs the vfd task (synth.tasks.vfd), which "
                           "is not available; use design = 'combined'",
                           key="scheme.delay.design") from None
    desired = tuple(_DESIRED.get(x, x) if isinstance(x, str) else float(x) for x in v.desired)
    fs = FilterSpec(length=v.length, n1=v.n1, k=v.k, s_omega=v.s_omega, s_d=v.s_d,
                    band_edges=tuple(v.band_edges), weights=tuple(v.weights), desired=desired)
    return g_closed_form(fs)
