"""Conversion of python-control transfer functions to synth systems."""

from __future__ import annotations

import numpy as np

from .continuous import ContinuousTF
from .discrete import DiscreteTF


def as_system(obj, *, fs_hz: float | None = None) -> DiscreteTF | ContinuousTF:
    """Accept a synth system or a python-control ``TransferFunction``.

    Parameters
    ----------
    obj : DiscreteTF, ContinuousTF or control.TransferFunction
        SISO; returned as is when already a synth system.
    fs_hz : float, optional
        Sampling rate (Hz) of a discrete ``TransferFunction`` with ``dt=True``.

    Examples
    --------
    >>> import control
    >>> as_system(control.tf([1.0], [1.0, -0.5], 1e-3)).fs_hz
    1000.0
    """
    if isinstance(obj, DiscreteTF | ContinuousTF):
        return obj
    try:
        import control
    except ImportError:  # pragma: no cover - control is a dependency
        control = None
    if control is not None and isinstance(obj, control.TransferFunction):
        if obj.ninputs != 1 or obj.noutputs != 1:
            raise ValueError(f"expected a SISO system, got {obj.noutputs}x{obj.ninputs}")
        num = np.asarray(obj.num[0][0], dtype=float)
        den = np.asarray(obj.den[0][0], dtype=float)
        if obj.dt in (None, 0):
            return ContinuousTF(num, den)
        dt = float(obj.dt) if obj.dt is not True else None
        if dt is None:
            if fs_hz is None:
                raise ValueError("a discrete TransferFunction with dt=True needs fs_hz")
            return DiscreteTF(num, den, fs_hz)
        return DiscreteTF(num, den, 1.0 / dt)
    raise TypeError(
        f"expected a DiscreteTF, ContinuousTF or control.TransferFunction, got {type(obj).__name__}"
    )
