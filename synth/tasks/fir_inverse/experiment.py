"""The identification experiments of Omidbeike et al. [1]_ Sec. IV, simulated or read back.

* :func:`run_experiments` -- one experiment per input on a simulated plant (the stand-in
  of :mod:`.mimo_stage`, the experiment's truth): white Gaussian noise (or, beyond [1]_, a
  multisine) on that input, all outputs recorded, measurement noise at a set SNR.
* :func:`identify` -- the ``[identification]`` section: the records of those experiments
  (or the measured records of ``identification.data``) and their ETFE
  (:func:`synth.measured.identify.etfe`, which sees the records only); with
  ``source = "measured"`` the measured FRF itself (:func:`measured_estimate`).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...measured.identify import Estimate, etfe
from ...plant import require_model

__all__ = ["identify", "measured_estimate", "run_experiments"]


def _multisine(period: int, rng) -> np.ndarray:
    """One period of a random-phase multisine with a flat spectrum, unit RMS."""
    spec = np.exp(2j * np.pi * rng.random(period // 2 + 1))
    spec[0] = 1.0
    spec[-1] = 1.0 if period % 2 == 0 else spec[-1]
    x = np.fft.irfft(spec, n=period)
    return x / np.std(x)


def run_experiments(plant, *, record_samples: int, snr_db: float, seed: int = 0,
                    period: int | None = None):
    """Simulate one white-noise experiment per input on ``plant``.

    Parameters
    ----------
    plant : synth.plant.Plant
        A plant whose model can be simulated (``model.simulate(u)``, as the stand-in
        :class:`.mimo_stage.ModalPlant`), asked for through :func:`synth.plant.require_model`.
    record_samples : int
        Length of each record.
    snr_db : float
        Measurement SNR of each output: the noise on output ``i`` has the RMS of
        the direct response of output ``i`` in experiment ``i`` divided by
        ``10^(snr_db/20)``; it is the same (a sensor property) in every experiment.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    period : int, optional
        Beyond the white Gaussian noise of [1]_: a random-phase multisine of ``period``
        samples with a flat amplitude spectrum on every bin, repeated (Pintelon and
        Schoukens, *System Identification: A Frequency Domain Approach*, ch. 2): with
        whole-period segments its ETFE has no leakage.  The first period (the
        transient) is simulated and dropped, so the records keep ``record_samples``.

    Returns
    -------
    u : ndarray, shape (m, record_samples, m)
        Inputs of experiment ``j`` (only column ``j`` is non-zero).
    y : ndarray, shape (m, record_samples, l)
        Measured outputs.

    Examples
    --------
    >>> from synth.tasks.fir_inverse.mimo_stage import ModalPlant
    >>> g = ModalPlant(20e3, [1000.0], [0.02], [[1.0], [0.5]], [[1.0, 0.2]])
    >>> u, y = run_experiments(g, record_samples=64, snr_db=60.0)
    >>> u.shape, y.shape, bool(np.all(u[0, :, 1] == 0))
    ((2, 64, 2), (2, 64, 2), True)
    """
    model = require_model(plant, needed_for="simulating the identification experiments "
                                            "(seed 004 Sec. IV)")
    rng = np.random.default_rng(seed)
    n_out, m = model.shape
    skip = 0 if period is None else period
    u = np.zeros((m, record_samples, m))
    y = np.zeros((m, record_samples, n_out))
    for j in range(m):
        if period is None:
            x = rng.standard_normal(record_samples)
        else:
            x = np.resize(_multisine(period, rng), record_samples + skip)
        uj = np.zeros((x.size, m))
        uj[:, j] = x
        u[j] = uj[skip:]
        y[j] = model.simulate(uj)[skip:]
    sigma = np.array([np.std(y[min(i, m - 1), :, i]) for i in range(n_out)]) / 10 ** (snr_db / 20)
    y += rng.standard_normal(y.shape) * sigma[None, None, :]
    return u, y


def measured_estimate(*measurements) -> Estimate:
    """Measured responses (:class:`~synth.measured.response.MeasuredResponse`) as the
    estimate the design reads: their own frequencies (any grid, not necessarily uniform),
    ``G`` of shape ``(n, out, in)``, ``segments = 0`` (not an ETFE of this task).

    Several measurements (a family) are stacked point after point: a least-squares fit on
    the stacked estimate is the joint fit to every member (the sum of the members' sums of
    squares), one filter for all.

    Parameters
    ----------
    *measurements : synth.measured.MeasuredResponse
        One, or a family's members.
    """
    def g(m):
        return m.H if m.H.ndim == 3 else m.H[:, None, None]
    return Estimate(frequency_hz=np.concatenate([m.frequency_hz for m in measurements]),
                    omega=np.concatenate([m.omega for m in measurements]),
                    G=np.concatenate([g(m) for m in measurements]),
                    fs_hz=float(measurements[0].fs_hz), segments=0)


def identify(spec) -> Estimate:
    """The ETFE of the ``[identification]`` section of ``spec`` (a :class:`.spec.FIRSpec`).

    With ``data`` (measured records) the ETFE is formed from them; otherwise the
    experiments are simulated on ``spec.plant`` (:func:`run_experiments`).
    ``excitation = "multisine"`` uses whole periods of ``2 (M - 1)`` samples with a boxcar
    window and no overlap (``segment_window`` and ``overlap`` do not apply).

    Parameters
    ----------
    spec : FIRSpec
    """
    idn = spec.identification
    if idn.source == "measured":
        return measured_estimate(*spec.measurements)
    window, overlap = idn.segment_window, idn.overlap
    if idn.data is not None:
        u, y = idn.data
    elif idn.excitation == "multisine":
        n = int(round(idn.record_s * spec.fs_hz)) // idn.nperseg * idn.nperseg  # whole periods
        u, y = run_experiments(spec.plant, record_samples=n, snr_db=idn.snr_db, seed=idn.seed,
                               period=idn.nperseg)
        window, overlap = "boxcar", 0.0
    else:
        u, y = run_experiments(spec.plant, record_samples=int(round(idn.record_s * spec.fs_hz)),
                               snr_db=idn.snr_db, seed=idn.seed)
    return etfe(u, y, fs_hz=spec.fs_hz, frequency_samples=idn.frequency_samples, window=window,
                overlap=overlap)
