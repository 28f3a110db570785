"""A scheme's RC path as the C exporter takes it from a task, and the checks of its parts.

A task exposes its loops through an optional ``rc_chains(design_dict, *, scan_hz=None,
n=None)`` returning ``{scheme: RCChain}`` (first entry: the default scheme); the chain is
the very :class:`~synth.harness.PluginLoop` the task simulates, so the generated C
(:mod:`synth.export.loop`) can be checked against :func:`~synth.harness.simulate` sample by
sample (tests/test_export_c.py).  :func:`check_farrow` and :func:`check_schedule` hold every
Farrow matrix and gain schedule to the harness stage it stands for, when
:func:`synth.export.program.build_program` lays the chain out as the engine's tables.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..harness import PluginLoop

__all__ = ["RCChain", "CHAINS", "FarrowProduct", "c_identifier", "check_farrow",
           "check_schedule", "farrow_convolve", "scheme_summaries"]

#: The chains of a :class:`~synth.harness.PluginLoop`, in the order the harness runs them.
CHAINS = ("rc_feedback", "rc_input", "rc")
# A Farrow matrix must give the stage's b at the scheme's d to these tolerances (relative,
# and absolute relative to the largest tap): it is the same polynomial evaluated two ways.
_FARROW_RTOL, _FARROW_ATOL = 1e-10, 1e-13
# A gain schedule must reproduce the stage's gain to this, relative to max(1, |gain|).
_SCHEDULE_TOL = 1e-12


def c_identifier(name: str) -> str:
    """A C identifier from a design or scheme name: lower case, ``[a-z0-9_]``.

    Parameters
    ----------
    name : str
        The name (with at least one letter or digit).

    Examples
    --------
    >>> c_identifier("seed000 fractional-RC")
    'seed000_fractional_rc'
    >>> c_identifier("FIRinv+F(z,d), kc = 0.25")
    'firinv_f_z_d_kc_0_25'
    >>> c_identifier("001 MRC")
    's_001_mrc'
    """
    s = re.sub(r"[^a-z0-9]+", "_", str(name).lower()).strip("_")
    if not s:
        raise ValueError(f"name {name!r}: no letter or digit to derive a C identifier from")
    return "s_" + s if s[0].isdigit() else s


def farrow_convolve(G, b) -> np.ndarray:
    """``B`` with ``sum_k B[:, k] d^k = conv(sum_k G[:, k] d^k, b)``: F(z,d) times a fixed FIR.

    Parameters
    ----------
    G : array_like, shape (n_taps, K + 1)
        Farrow coefficients, ``G[n, k]`` of ``d^k z^-n``.
    b : array_like
        The FIR's taps.

    Examples
    --------
    >>> farrow_convolve([[0.0, 1.0], [1.0, -1.0]], [1.0, 1.0]).tolist()
    [[0.0, 1.0], [1.0, 0.0], [1.0, -1.0]]
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    b = np.asarray(b, dtype=float)
    return np.column_stack([np.convolve(G[:, k], b) for k in range(G.shape[1])])


@dataclass(frozen=True)
class FarrowProduct:
    """A stage numerator ``b_n(d) = conv(sum_k G[:, k] d^k, b)``: F(z,d) times a fixed FIR
    (the learning filter's ZPETC numerator, a low-pass's), kept apart so the exporter can
    pair the fixed FIR's zeros with the stage's poles (:mod:`synth.export.realise`).

    Attributes
    ----------
    G : ndarray, shape (n_taps, K + 1)
    b : ndarray
    """

    G: np.ndarray
    b: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        """The product's Farrow matrix (:func:`farrow_convolve`)."""
        return farrow_convolve(self.G, self.b)


@dataclass(frozen=True)
class RCChain:
    """One scheme's RC path at one scan frequency, as a task hands it to the exporter.

    Attributes
    ----------
    scheme : str
        The scheme's name (``FDFRC``, ``MRC``, a compose ``[[scheme]]`` name, ...).
    loop : synth.harness.PluginLoop
        The loop the task simulates (its gain schedules over ``n`` samples when asked).
    scan_hz : float
        The scan frequency the delays belong to.
    n_tilde : int
        ``N~``, the integer part of the period in samples.
    d : float or None
        The fractional delay (None when the scheme has none).
    m : int or None
        The phase lead of the learning filter.
    farrow : mapping
        ``{(chain, index): B}`` for stages whose numerator is ``b_n(d) = sum_k B[n][k] d^k``
        (``chain`` one of :data:`CHAINS`), or a :class:`FarrowProduct`; the C engine
        re-evaluates it when ``d`` is set.
    schedules : mapping
        ``{(chain, index): (knots, values)}``: the stage's gain is
        ``numpy.interp(k, knots, values)`` at sample ``k`` (held outside the knots).
    products : mapping
        ``{(chain, index): (taps, b)}`` for stages without ``F(z,d)`` whose numerator is
        ``conv(taps, b)``, ``b`` a fixed FIR whose zeros the exporter may pair with the
        stage's poles (as :class:`FarrowProduct` does for ``F(z,d)``).
    notes : mapping
        ``{(chain, index): text}``: what the stage is and the paper equation it implements.
    equation : str
        The scheme's RC path as a formula with its source.
    """

    scheme: str
    loop: PluginLoop
    scan_hz: float
    n_tilde: int
    d: float | None
    m: int | None
    farrow: Mapping = field(default_factory=dict)
    schedules: Mapping = field(default_factory=dict)
    products: Mapping = field(default_factory=dict)
    notes: Mapping = field(default_factory=dict)
    equation: str = ""

    @property
    def inject(self) -> str:
        return self.loop.inject

    def stages(self):
        """``[(chain, index, Stage)]`` in the harness's order ``M, E, L``."""
        out = []
        lp = self.loop
        chains = {"rc_feedback": lp.rc_feedback or (), "rc_input": lp.rc_input, "rc": lp.rc}
        for ch in CHAINS:
            out += [(ch, i, s) for i, s in enumerate(chains[ch])]
        return out


def check_farrow(where: str, fb, s, d) -> np.ndarray:
    """A Farrow numerator ``b(d) = B d^k`` as an array, checked to give stage ``s``'s ``b`` at
    ``d``.

    Parameters
    ----------
    where : str
        The stage's name, for errors.
    fb : array_like, shape (n_taps, K + 1), or FarrowProduct
        ``B``.
    s : synth.harness.Stage
    d : float or None
        The scheme's fractional delay.
    """
    B = np.atleast_2d(np.asarray(fb.matrix if isinstance(fb, FarrowProduct) else fb,
                                 dtype=float))
    if d is None:
        raise ValueError(f"{where}: a Farrow stage needs the scheme's d")
    b_at_d = B @ (float(d) ** np.arange(B.shape[1]))
    if B.shape[0] != s.b.size or not np.allclose(b_at_d, s.b, rtol=_FARROW_RTOL,
                                                 atol=_FARROW_ATOL * np.max(np.abs(s.b))):
        raise ValueError(f"{where}: farrow matrix B ({B.shape[0]} taps) does not give "
                         f"the stage's numerator b ({s.b.size} taps) at d = {d}")
    return B


def check_schedule(where: str, sc, s) -> tuple[np.ndarray, np.ndarray]:
    """A gain schedule ``(knots, values)`` as arrays, checked to reproduce stage ``s``'s gain.

    Parameters
    ----------
    where : str
        The stage's name, for errors.
    sc : tuple of array_like
        Knots (sample indices, non-decreasing) and values.
    s : synth.harness.Stage
    """
    x, y = (np.asarray(v, dtype=float).ravel() for v in sc)
    if x.size == 0 or x.shape != y.shape or np.any(np.diff(x) < 0):
        raise ValueError(f"{where}: schedule: expected non-decreasing knots and as "
                         f"many values, got {x.size} knots and {y.size} values")
    if s.is_scheduled:
        ref = np.interp(np.arange(s.gain.size, dtype=float), x, y)
        if not np.allclose(ref, s.gain, rtol=0, atol=_SCHEDULE_TOL * max(1, np.abs(y).max())):
            raise ValueError(f"{where}: schedule (knots {x.tolist()}, values "
                             f"{y.tolist()}) does not reproduce the stage's gain")
    elif abs(y[-1] - s.gain) > _SCHEDULE_TOL * max(1.0, abs(s.gain)):
        raise ValueError(f"{where}: schedule ends at {y[-1]}, the stage's gain is "
                         f"{s.gain}")
    return x, y


def scheme_summaries(chains: Mapping[str, RCChain]) -> list[dict]:
    """``[{scheme, scan_hz, n_tilde, d, m, inject}]`` of ``chains`` (the header's macros).

    Parameters
    ----------
    chains : mapping of str to RCChain
        The exported chains.
    """
    return [{"scheme": c.scheme, "scan_hz": c.scan_hz, "n_tilde": c.n_tilde, "d": c.d,
             "m": c.m, "inject": c.inject} for c in chains.values()]

