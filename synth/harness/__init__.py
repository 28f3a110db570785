"""The shared closed-loop harness: plug-in RC loops, time simulation, signals and metrics.

The loop and its simulation:

* :mod:`~synth.harness.plugin_loop` -- :class:`PluginLoop` and the
  frequency-domain functions (``S``, ``T``, ``L``) of the loop.
* :mod:`~synth.harness.stages` -- :class:`Stage`, the RC stages and chains.
* :mod:`~synth.harness.statespace` -- :class:`StateSpace` and the controller
  constructors (:func:`pi_state_space`, :func:`unity_feedback`, ...).
* :mod:`~synth.harness.small_gain` -- :func:`small_gain`, ``rho = |h - N_f Gamma|`` of a
  plug-in loop, and :func:`~synth.harness.small_gain.rc_parts`, its RC chain's responses.
* :mod:`~synth.harness.simulate` -- :func:`simulate`, a numba ring-buffer kernel.
* :mod:`~synth.harness.steady_state` -- the periodic steady state of a linear loop
  (:func:`periodic_steady_state`, :func:`periodic_rms`);
  :mod:`~synth.harness.almost_periodic` -- that of a scan rate with no short sample period
  (the triangle's harmonic series, its tail bounded).
* :mod:`~synth.harness.signals` -- triangles, modified triangle, noise, impulses.
* :mod:`~synth.harness.metrics` -- steady-state ``e_max`` / ``e_rms`` and their
  frequency-domain prediction.
* :mod:`~synth.harness.hysteresis` -- the Coleman-Hodgdon operator of C.-X. Li et al.
  (2015) [1]_.

The gain schedule of an RC stage: :mod:`~synth.harness.gain_schedule`.

The checks of a certificate (grids, continuum proofs, measured-data checks) are
:mod:`synth.certify`.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning stage
   using modified repetitive control", IEEE Transactions on Automation Science and Engineering,
   2015.
"""

from .hysteresis import ColemanHodgdon
from .metrics import (
    TrackingErrors,
    periodic_spectrum,
    predicted_steady_state_error,
    predicted_steady_state_rms,
    steady_state_window,
    tracking_errors,
)
from .plugin_loop import PluginLoop
from .signals import (
    Harmonics,
    band_limited_noise,
    impulses,
    modified_triangle,
    schedule,
    triangle,
    triangle_from_harmonics,
    triangle_harmonics,
)
from .simulate import SimResult, filter_chain, simulate
from .small_gain import small_gain
from .stages import Stage, chain_response
from .statespace import (
    StateSpace,
    as_state_space,
    pi_state_space,
    two_degree_of_freedom,
    unity_feedback,
)
from .steady_state import (
    SteadyState,
    periodic_rms,
    periodic_steady_state,
    periodic_steady_states,
    sample_period,
)

__all__ = [
    "ColemanHodgdon",
    "Harmonics",
    "PluginLoop",
    "SimResult",
    "Stage",
    "StateSpace",
    "TrackingErrors",
    "as_state_space",
    "band_limited_noise",
    "chain_response",
    "filter_chain",
    "impulses",
    "modified_triangle",
    "periodic_spectrum",
    "pi_state_space",
    "predicted_steady_state_error",
    "predicted_steady_state_rms",
    "schedule",
    "simulate",
    "steady_state_window",
    "tracking_errors",
    "triangle",
    "triangle_from_harmonics",
    "triangle_harmonics",
    "two_degree_of_freedom",
    "unity_feedback",
    "small_gain",
    "SteadyState",
    "periodic_steady_state",
    "periodic_rms",
    "periodic_steady_states",
    "sample_period",
]
