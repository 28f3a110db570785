"""Seed 000's WLS F(z,d) (eq. 6-16) taken from the ``vfd`` task (no second copy here)."""

from __future__ import annotations

from ...errors import ProblemError

__all__ = ["paper_wls"]


def paper_wls(v):
    """``G`` of seed 000 eq. (16) for the lengths, grids and bands of ``v`` (task ``vfd``)."""
    try:
        from .. import vfd as _vfd  # noqa: F401
    except ImportError:
        raise ProblemError("delay.design = 'wls' needs the vfd task (synth.tasks.vfd), which "
                           "is not installed; use design = 'combined'",
                           key="scheme.delay.design") from None
    raise ProblemError("the vfd task's WLS entry point is not wired yet",
                       key="scheme.delay.design")
