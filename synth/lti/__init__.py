"""Linear time-invariant building blocks: plants, frequency responses, Butterworth.

Discrete-time systems are rational functions of ``z`` with polynomial
coefficients in *descending* powers of ``z`` (the convention of
:func:`numpy.polyval`, :func:`scipy.signal.freqz_zpk` and python-control).
Frequency responses are evaluated on grids: ``omega`` in rad/sample for
discrete time, ``omega_rad_s`` for continuous time.

A system built from factors (:meth:`DiscreteTF.from_zpk`, :meth:`DiscreteTF.from_factors`,
:func:`butterworth`, a product or closed loop of factored systems, a ZOH sampling) keeps
its zeros, poles and gain (``factors``) and computes its poles, zeros, responses and
realisations from them (:mod:`synth.factored`); ``num``/``den`` are then derived, for
display and export.  High-rate loops need this: their poles crowd ``z = 1``.

Long delays never appear here as polynomials (python-control issue #344:
``z^-N`` transfer functions with large ``N`` hang or lose accuracy).  On a
grid a delay of ``N`` samples is the factor ``exp(-1j * omega * N)``, see
:func:`delay_response`; in time it is a ring buffer (:mod:`synth.harness`).

Modules
-------
* :mod:`.discrete` -- :class:`DiscreteTF`, :func:`pi_controller`;
* :mod:`.continuous` -- :class:`ContinuousTF`, :func:`butterworth`;
* :mod:`.responses` -- :func:`delay_response`, :func:`fir_response`, :func:`zero_phase_taps`;
* :mod:`.loops` -- :func:`feedback`, :func:`require_stable_loop`;
* :mod:`.interop` -- :func:`as_system` (python-control ``TransferFunction``);
* :mod:`.polynomials` -- coefficient lists and zero/pole/gain factors behind the systems.
"""

from .continuous import ContinuousTF, butterworth
from .discrete import DiscreteTF, pi_controller
from .interop import as_system
from .loops import feedback, require_stable_loop
from .responses import delay_response, fir_response, zero_phase_taps

__all__ = [
    "DiscreteTF",
    "ContinuousTF",
    "as_system",
    "butterworth",
    "delay_response",
    "feedback",
    "fir_response",
    "pi_controller",
    "require_stable_loop",
    "zero_phase_taps",
]
