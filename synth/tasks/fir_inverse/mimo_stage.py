"""The documented 3x3 stand-in for the monolithic stage of Omidbeike et al. [1]_.

The paper publishes no model of its stage,
only that it is a square MIMO system (inputs ``u_z, u_theta_x, u_theta_y``,
outputs ``d_z, theta_x, theta_y``, Sec. III) sampled at 20 kHz, and that what
makes model-based inversion hard is lightly damped modes, cross-coupling and
non-minimum-phase (NMP) zeros (Sec. I).  The stand-in is a modal model with
exactly those features, in units of the nominal range (input 1 = full drive,
output 1 = full range), so the plant ``G`` and the product ``G F`` can be
compared on one dB scale::

    G(s) = A(s) * sum_r phi_r psi_r^T * w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)

with ``A(s) = w_a / (s + w_a)`` the high-voltage amplifier's bandwidth, each
mode discretised exactly by zero-order hold (ZOH) and an input delay of
``delay`` samples (the DAC / computation delay).  The relative degree 3 of
``A(s) g_r(s)`` makes ZOH produce sampling zeros outside the unit circle:
every element, and the MIMO plant itself, is NMP (see
:meth:`ModalPlant.transmission_zeros`).

The stand-in implements the plant interface of :mod:`synth.plant`
(``frequency_response``, ``fs_hz``, ``model``).  It is the *truth* of a simulated
experiment: its polynomials are known, so its ``model`` is itself; they are read only
through :func:`synth.plant.require_model` by the time simulations that produce the
identification records (:mod:`.experiment`) and the triangle tracking of the evaluation.
The design never reads them: it sees only the estimate ([1]_ is model-less).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, signal

__all__ = ["ModalPlant"]


def _zoh_mode(f_hz: float, zeta: float, amp_hz: float | None, fs_hz: float):
    """ZOH discretisation of ``A(s) w^2/(s^2 + 2 zeta w s + w^2)``: (b, a), descending z."""
    w = 2 * np.pi * f_hz
    num = np.array([w * w])
    den = np.array([1.0, 2 * zeta * w, w * w])
    if amp_hz is not None:
        wa = 2 * np.pi * amp_hz
        num = num * wa
        den = np.polymul(den, [1.0, wa])
    b, a, _ = signal.cont2discrete((num, den), 1.0 / fs_hz, method="zoh")
    b = np.atleast_1d(np.squeeze(b)).astype(float)
    a = np.asarray(a, dtype=float)
    b = np.concatenate([np.zeros(a.size - b.size), b])
    b[np.abs(b) < 1e-12 * np.max(np.abs(b))] = 0.0  # the strictly proper leading zero
    return b / a[0], a / a[0]


@dataclass(frozen=True)
class ModalPlant:
    """A square MIMO modal plant, ZOH-discretised (the stand-in for the stage of Omidbeike et al.).

    Parameters
    ----------
    fs_hz : float
        Sampling rate (Omidbeike et al. Sec. III: 20 kHz).
    mode_hz, damping : array_like, shape (r,)
        Natural frequencies and damping ratios of the modes.
    output_shapes : array_like, shape (l, r)
        ``phi_r`` as columns: how mode ``r`` appears in each output.
    input_shapes : array_like, shape (r, m)
        ``psi_r^T`` as rows: how each input excites mode ``r``.
    amplifier_hz : float or None
        Corner of the first-order amplifier ``A(s)`` (``None``: no amplifier pole).
    delay : int
        Input delay in samples.
    outputs, inputs : tuple of str
        Channel names.

    Examples
    --------
    >>> g = ModalPlant(20e3, [1000.0], [0.02], [[1.0]], [[1.0]], amplifier_hz=None)
    >>> round(float(abs(g.frequency_response(np.array([0.0]))[0, 0, 0])), 12)
    1.0
    >>> from synth.plant import Plant
    >>> isinstance(g, Plant), g.model is g
    (True, True)
    """

    fs_hz: float
    mode_hz: np.ndarray
    damping: np.ndarray
    output_shapes: np.ndarray
    input_shapes: np.ndarray
    amplifier_hz: float | None = None
    delay: int = 0
    outputs: tuple = ()
    inputs: tuple = ()
    _modes: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        for name in ("mode_hz", "damping", "output_shapes", "input_shapes"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        r = self.mode_hz.size
        if self.damping.shape != (r,):
            raise ValueError(f"damping: expected {r} values (one per mode), "
                             f"got shape {self.damping.shape}")
        if self.output_shapes.ndim != 2 or self.output_shapes.shape[1] != r:
            raise ValueError(f"output_shapes: expected shape (outputs, {r}), "
                             f"got {self.output_shapes.shape}")
        if self.input_shapes.ndim != 2 or self.input_shapes.shape[0] != r:
            raise ValueError(f"input_shapes: expected shape ({r}, inputs), "
                             f"got {self.input_shapes.shape}")
        n_out, m = self.shape
        if not self.outputs:
            object.__setattr__(self, "outputs", tuple(f"y{i}" for i in range(n_out)))
        if not self.inputs:
            object.__setattr__(self, "inputs", tuple(f"u{j}" for j in range(m)))
        modes = tuple(_zoh_mode(f, z, self.amplifier_hz, self.fs_hz)
                      for f, z in zip(self.mode_hz, self.damping, strict=True))
        object.__setattr__(self, "_modes", modes)

    @property
    def model(self) -> ModalPlant:
        """The parametric model (:mod:`synth.plant`): the stand-in itself, whose polynomials
        are known; what needs them asks through :func:`synth.plant.require_model`."""
        return self

    @property
    def measurement(self) -> None:
        """``None``: a model, not measured data (:mod:`synth.plant`)."""
        return None

    @property
    def shape(self) -> tuple[int, int]:
        """``(outputs, inputs)``."""
        return self.output_shapes.shape[0], self.input_shapes.shape[1]

    @property
    def mode_filters(self) -> tuple:
        """The ZOH mode filters ``(b, a)`` in descending powers of ``z``."""
        return self._modes

    def frequency_response(self, omega) -> np.ndarray:
        """``G(e^{j omega})`` on a grid (rad/sample), shape ``(len(omega), l, m)``.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        omega = np.asarray(omega, dtype=float)
        z = np.exp(1j * omega)
        g = np.zeros((omega.size, *self.shape), dtype=complex)
        for r, (b, a) in enumerate(self._modes):
            h = np.polyval(b, z) / np.polyval(a, z)
            g += h[:, None, None] * np.outer(self.output_shapes[:, r], self.input_shapes[r])
        return g * np.exp(-1j * omega * self.delay)[:, None, None]

    def simulate(self, u) -> np.ndarray:
        """Output ``y`` (shape ``(n, l)``) for input ``u`` (shape ``(n, m)``), from rest.

        Parameters
        ----------
        u : array_like, shape (n, m)
        """
        u = np.asarray(u, dtype=float)
        if u.ndim != 2 or u.shape[1] != self.shape[1]:
            raise ValueError(f"u: expected shape (n, {self.shape[1]}), got {u.shape}")
        n = u.shape[0]
        ud = np.zeros_like(u)
        ud[self.delay:] = u[: n - self.delay]
        y = np.zeros((n, self.shape[0]))
        for r, (b, a) in enumerate(self._modes):
            y += np.outer(signal.lfilter(b, a, ud @ self.input_shapes[r]),
                          self.output_shapes[:, r])
        return y

    def element_tf(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Element ``G_ij(z)`` (without the input delay) as ``(num, den)``, descending ``z``.

        Parameters
        ----------
        i, j : int
            Output and input index.
        """
        num, den = np.zeros(1), np.ones(1)
        for r, (b, a) in enumerate(self._modes):
            c = self.output_shapes[i, r] * self.input_shapes[r, j]
            num = np.polyadd(np.polymul(num, a), np.polymul(c * b, den))
            den = np.polymul(den, a)
        return np.trim_zeros(num, "f"), den

    def element_zeros(self) -> dict:
        """Zeros of every element ``G_ij`` (delay excluded): ``{(i, j): zeros}``."""
        n_out, m = self.shape
        return {(i, j): np.roots(self.element_tf(i, j)[0]) for i in range(n_out) for j in range(m)}

    def transmission_zeros(self) -> np.ndarray:
        """Finite invariant zeros of the MIMO plant (delay excluded).

        The generalised eigenvalues of the Rosenbrock pencil
        ``[[A - zI, B], [C, D]]`` of the modal state-space realisation.
        """
        blocks = []
        for r, (b, a) in enumerate(self._modes):
            n = a.size - 1
            am = np.zeros((n, n))
            am[0] = -a[1:]
            am[1:, :-1] = np.eye(n - 1)
            bm = np.zeros((n, 1))
            bm[0, 0] = 1.0
            cm = (b[1:] - b[0] * a[1:])[None, :]
            dm = b[0]
            blocks.append((am, bm @ self.input_shapes[r][None, :],
                           self.output_shapes[:, r][:, None] @ cm,
                           dm * np.outer(self.output_shapes[:, r], self.input_shapes[r])))
        A = linalg.block_diag(*[blk[0] for blk in blocks])
        B = np.vstack([blk[1] for blk in blocks])
        C = np.hstack([blk[2] for blk in blocks])
        D = sum(blk[3] for blk in blocks)
        n = A.shape[0]
        n_out, m = self.shape
        pencil_a = np.block([[A, B], [C, D]])
        pencil_b = linalg.block_diag(np.eye(n), np.zeros((n_out, m)))
        z = linalg.eigvals(pencil_a, pencil_b)
        return z[np.isfinite(z)]
