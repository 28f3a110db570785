"""The product checks of the FIR inverse proven over the whole band (Omidbeike et al. [1]_).

``T = G F z^q`` of the modal stand-in ``G = z^-delay sum_r phi_r psi_r^T H_r(z)`` and the FIR
matrix ``F`` is, element by element, a sum over the modes of rational functions:
``T_ij = z^(q - delay) sum_r H_r(z) phi_ir sum_k psi_rk F_kj(z)``.  Each term is one block of
:mod:`synth.certify.enclosure` (the mode's ZOH filter times an FIR, the taps' exponents
counted from the centre), so on every cell of the band each ``T_ij`` is enclosed in a disc.
Then

* ``small_gain_band``: ``s_max(T - I) <= s_max(T_c - I) + ||R||_F`` on a cell whose element
  discs have centres ``T_c`` and radii ``R`` (Weyl: ``s_max(A + D) <= s_max(A) + s_max(D)``
  and ``s_max(D) <= ||D||_F``);
* ``diag_error_db``: ``|20 log10 |T_ii||`` at most the larger of its values at the ends of the
  interval ``|T_ii|`` is enclosed in.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...certify.discs import Disc, SumBlock, ZBlock
from ...certify.enclosure import enclosure_check
from .metrics import smax

__all__ = ["element_blocks", "continuum_checks"]


def element_blocks(plant, taps, q: int) -> list[list[SumBlock]]:
    """``T_ij`` of ``plant`` (a :class:`~.mimo_stage.ModalPlant`) and ``taps`` (shape
    ``(inputs, outputs, L)``, ``F_kj = sum_n taps[k, j, n] z^-n``) as sums of blocks.

    Parameters
    ----------
    plant : ModalPlant
    taps : array_like, shape (inputs, outputs, L)
        Causal taps of ``F``.
    q : int
        Delay of the product ``G F ~ z^-q``.
    """
    taps = np.asarray(taps, dtype=float)
    n_out, n_in = plant.shape
    length = taps.shape[-1]
    shift = int(q) - int(plant.delay) - (length - 1)
    out = []
    for i in range(n_out):
        row = []
        for j in range(taps.shape[1]):
            parts = []
            for r, (b, a) in enumerate(plant.mode_filters):
                fir = plant.output_shapes[i, r] * (plant.input_shapes[r] @ taps[:, j, :])
                parts.append(ZBlock(np.polymul(b, fir), np.asarray(a, float), shift))
            row.append(SumBlock(tuple(parts)))
        out.append(row)
    return out


def _product_error(*elements):
    """``s_max(T - I)``: on arrays its value, on discs the Weyl enclosure."""
    n = int(round(len(elements) ** 0.5))
    if isinstance(elements[0], Disc):
        c = np.stack([e.c for e in elements], axis=-1).reshape(-1, n, n) - np.eye(n)
        r = np.stack([e.r for e in elements], axis=-1)
        return Disc(smax(c), np.sqrt(np.sum(r ** 2, axis=-1)))
    e = np.stack(elements, axis=-1).reshape(-1, n, n) - np.eye(n)
    return smax(e)


def _diag_db(*diagonal):
    """``max_i |20 log10 |T_ii||``: on discs the larger at the ends of each ``|T_ii|``."""
    if isinstance(diagonal[0], Disc):
        worst = []
        for d in diagonal:
            hi, lo = np.abs(d.c) + d.r, np.abs(d.c) - d.r
            with np.errstate(divide="ignore", invalid="ignore"):
                worst.append(np.where(lo > 0, np.maximum(np.abs(20 * np.log10(hi)),
                                                         np.abs(20 * np.log10(lo))), np.inf))
        return Disc(np.max(worst, axis=0), 0.0)
    return np.max([np.abs(20 * np.log10(np.abs(d))) for d in diagonal], axis=0)


def continuum_checks(plant, taps, q: int, omega, band_hz, diag_tolerance_db: float) -> tuple:
    """``small_gain_band`` and ``diag_error_db`` of ``plant`` (a
    :class:`~.mimo_stage.ModalPlant`) on the band's points of ``omega`` (the verification grid)
    and proven between them, over the whole of ``band_hz``.

    Parameters
    ----------
    plant : ModalPlant
    taps : array_like, shape (inputs, outputs, L)
        Causal taps of ``F``.
    q : int
        Delay of the product.
    omega : ndarray
        Verification grid (rad/sample).
    band_hz : tuple of float
        ``(lo, hi)`` in Hz.
    diag_tolerance_db : float
        Bound of ``diag_error_db`` (dB).
    """
    blocks = element_blocks(plant, taps, q)
    n = len(blocks)
    f = omega * plant.fs_hz / (2 * np.pi)
    w = omega[(f >= band_hz[0]) & (f <= band_hz[1])]
    band = tuple(2 * np.pi * np.asarray(band_hz, float) / plant.fs_hz)
    text = f"[{band_hz[0]:g}, {band_hz[1]:g}] Hz"
    common = {"omega": w, "band": band, "fs_hz": plant.fs_hz}
    return (
        enclosure_check("small_gain_band", _product_error, [b for row in blocks for b in row],
                        bound=1.0, **common,
                        description=f"max over {text} of s_max(I - G F z^q) on the true plant "
                                    "(RC/ILC learning filter convergence, seed 004 refs. [16, "
                                    "17]), proven between the grid points"),
        enclosure_check("diag_error_db", _diag_db, [blocks[i][i] for i in range(n)],
                        bound=diag_tolerance_db, **common,
                        description=f"worst |20 log10 |(G F z^q)_ii|| over {text} (seed 004 "
                                    "Fig. 4), proven between the grid points"),
    )
