"""The plant interface: what every task may ask of a stage.

A task reads its plant through three things only:

``frequency_response(omega)``
    The complex response on any grid (``omega`` in rad/sample for a discrete plant,
    rad/s for a continuous one); shape ``omega.shape`` for SISO, ``(len(omega), out, in)``
    for MIMO.
``fs_hz``
    The sampling rate of a discrete plant, ``None`` for a continuous one.
``model``
    A parametric model (:class:`~synth.lti.DiscreteTF` / :class:`~synth.lti.ContinuousTF`,
    or an object a task documents) or ``None`` when the plant is only *measured*.
    Everything that needs polynomials (a ZPETC inverse, closed-loop poles, a time
    simulation) asks for it through :func:`require_model`: the one place where the
    decision "this design needs a model" is made and explained.

:class:`~synth.lti.DiscreteTF` and :class:`~synth.lti.ContinuousTF` implement the interface
(their ``model`` is themselves). What each task needs beyond the frequency response:

=================  ==========================================================================
task               needs a model for
=================  ==========================================================================
``vfd``            the ZPETC inverse of the baseline closed loop (seed 000 eq. 17-18), poles
``mrc_lowpass``    the ZPETC inverse of the plant (seed 001 eq. 4-6), poles
``continuous_rc``  the time simulation of the digital implementation only
``fir_inverse``    nothing: the design is model-less (seed 004); the stand-in plant is
                   simulated to produce the identification records
``compose``        whatever its parts need (ZPETC, the time simulation)
=================  ==========================================================================

A certificate evaluated on a measured response says nothing between the measured
points or outside the measured band (docs/design-notes.md).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import ProblemError

__all__ = ["Plant", "require_model"]


@runtime_checkable
class Plant(Protocol):
    """A stage as every task sees it (see the module docstring).

    Examples
    --------
    >>> from synth.lti import DiscreteTF
    >>> p = DiscreteTF([0.5], [1.0, -0.5], 50e3)
    >>> isinstance(p, Plant), p.fs_hz, p.model is p
    (True, 50000.0, True)
    """

    @property
    def fs_hz(self) -> float | None: ...

    @property
    def model(self) -> Any | None: ...

    def frequency_response(self, omega) -> np.ndarray: ...


def require_model(plant, *, needed_for: str, key: str = "plant"):
    """The plant's parametric model, or a :class:`ProblemError` saying why one is needed.

    Parameters
    ----------
    plant : Plant
    needed_for : str
        What needs the model, in words ("the ZPETC inverse of seed 000 eq. 18").
    key : str
        The problem-file key of the plant, for the message.

    Examples
    --------
    >>> from synth.lti import DiscreteTF
    >>> p = DiscreteTF([0.5], [1.0, -0.5], 50e3)
    >>> require_model(p, needed_for="a ZPETC inverse") is p
    True
    """
    if not isinstance(plant, Plant):
        raise ProblemError(f"expected a plant with frequency_response, fs_hz and model, got "
                           f"{type(plant).__name__}", key=key)
    model = plant.model
    if model is None:
        raise ProblemError(f"{needed_for} needs a parametric model of the plant, but this plant "
                           "is a measured frequency response only; give the model keys (num/den "
                           "or factors) with the measurement beside them", key=key)
    return model

