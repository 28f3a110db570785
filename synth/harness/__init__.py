"""The shared closed-loop harness: plug-in RC loops, time simulation, signals, metrics.

* :mod:`~synth.harness.loops` -- :class:`PluginLoop`, :class:`Stage` and the
  frequency-domain functions (``S``, ``T``, ``L``) of the loop.
* :mod:`~synth.harness.simulate` -- :func:`simulate`, a numba ring-buffer kernel.
* :mod:`~synth.harness.signals` -- triangles, modified triangle, noise, impulses.
* :mod:`~synth.harness.metrics` -- steady-state ``e_max`` / ``e_rms`` and their
  frequency-domain prediction.
* :mod:`~synth.harness.hysteresis` -- the Coleman-Hodgdon operator of seed 001.
"""

from .hysteresis import ColemanHodgdon
from .loops import (
    PluginLoop,
    Stage,
    StateSpace,
    as_state_space,
    chain_response,
    pi_state_space,
    two_degree_of_freedom,
    unity_feedback,
)
from .simulate import SimResult, simulate

__all__ = [
    "ColemanHodgdon",
    "PluginLoop",
    "SimResult",
    "Stage",
    "StateSpace",
    "as_state_space",
    "chain_response",
    "pi_state_space",
    "simulate",
    "two_degree_of_freedom",
    "unity_feedback",
]
