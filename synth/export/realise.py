"""How each stage of an exported RC loop is realised: an FIR, cascaded biquads, or both.

The harness keeps a stage as ``z^-D b(z)/a(z)`` (``b``, ``a`` in powers of ``z^-1``) and runs
it in double precision as one direct form.  In single precision or fixed point that form does
not realise the filter that was certified: an eighth-order denominator with poles crowding
``z = 1`` at 100 kHz loses its poles to coefficient rounding.  :func:`realise_stage` picks,
per stage (the reasons are in docs/export-numerics.md):

* ``fir`` -- ``a = 1``: a direct-form FIR on the stage's ring buffer (an ``F(z,d)`` stage
  keeps its Farrow taps, re-evaluated when ``d`` is set).  Its rounding error is bounded by
  ``n_b u sum |b_i x_i|`` whatever the taps;
* ``sos`` -- ``n_b <= n_a``, a fixed numerator: the stage's zeros and poles (its own factors
  where the task kept them, otherwise the roots of ``b`` and ``a``) paired into second-order
  sections, nearest poles and zeros together, the sections closest to the unit circle last
  (:func:`scipy.signal.zpk2sos`), each run in direct form II transposed;
* ``fir+sos`` -- a long or variable numerator over a short denominator (the ``F(z,d)`` and
  learning-filter stages of Li et al.'s FDFRC, whose numerator is a 6-to-18-tap FIR):
  the numerator as an FIR (the roots of a long FIR are ill-conditioned, a Farrow numerator
  has none that hold for every ``d``), followed by the poles as all-pole sections; where the
  task gives the numerator as taps times a fixed FIR (``factor``) and a pole lies near
  ``z = 1``, the fixed FIR's zeros nearest the poles share their sections.

Every realisation is checked against the stage it stands for: its response in double
precision must equal the stage's to :data:`RESPONSE_RTOL` on a grid of 4097 frequencies, or
the export is refused naming the stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = ["Realisation", "realise_stage", "merge_stages", "mergeable", "sos_response",
           "RESPONSE_RTOL"]

#: A realisation's double-precision response must equal its stage's to this, relative to the
#: stage's peak: the same zeros and poles evaluated another way, but the roots of an
#: eighth-order polynomial with clustered roots (a Thiran-Butterworth product) move by about
#: 3e-9 -- far below what float32 resolves, and the certificate is re-evaluated on the
#: sections themselves.
RESPONSE_RTOL = 1e-7
_GRID = np.linspace(0.0, np.pi, 4097)


@dataclass(frozen=True)
class Realisation:
    """One stage as the exported engine runs it: ``y = g [z^-D fir(z) prod_j sos_j(z)] x``.

    Attributes
    ----------
    kind : {"filter", "loop"}
        As :class:`synth.harness.Stage`.
    delay : int
        ``D`` samples (a ring buffer).
    fir : ndarray
        The FIR taps in powers of ``z^-1`` (``[k]`` for a pure pole-zero cascade).
    sos : ndarray, shape (n_sections, 5)
        ``b0, b1, b2, a1, a2`` of each section ``(b0 + b1 z^-1 + b2 z^-2)/(1 + a1 z^-1 +
        a2 z^-2)``, in the order they run.
    method : {"fir", "sos", "fir+sos"}
    reason : str
        Why this structure (one line, for the export's report).
    fir_factor : ndarray or None
        For a variable numerator given as ``F(z,d)`` times a fixed FIR: the fixed FIR the
        variable taps are convolved with in :attr:`fir` (the sections' gain and the fixed
        zeros no pole pairs with); a Farrow matrix is convolved with it.
    """

    kind: str
    delay: int
    fir: np.ndarray
    sos: np.ndarray
    method: str
    reason: str
    fir_factor: np.ndarray | None = None

    @property
    def n_sections(self) -> int:
        return int(self.sos.shape[0])

    def response(self, omega, fir=None, sos=None) -> np.ndarray:
        """``z^-D fir(z) prod sos(z)`` on ``omega`` (rad/sample), without the gain.

        Parameters
        ----------
        omega : array_like
            Frequencies.
        fir, sos : array_like, optional
            Other coefficients of the same structure (e.g. rounded to a target's format).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        fir = self.fir if fir is None else np.asarray(fir, float)
        sos = self.sos if sos is None else np.asarray(sos, float)
        zinv = np.exp(-1j * omega)
        h = np.polyval(fir[::-1], zinv) * np.exp(-1j * omega * self.delay)
        return h * sos_response(sos, omega)


def sos_response(sos, omega) -> np.ndarray:
    """The product of the sections' responses on ``omega`` (rad/sample).

    Parameters
    ----------
    sos : array_like, shape (n, 5)
        ``b0, b1, b2, a1, a2`` per section.
    omega : array_like
        Frequencies.

    Examples
    --------
    >>> import numpy as np
    >>> complex(sos_response([[1.0, 0.0, 0.0, -0.5, 0.0]], [0.0])[0])  # 1/(1 - 0.5)
    (2+0j)
    """
    sos = np.asarray(sos, dtype=float).reshape(-1, 5)
    zinv = np.exp(-1j * np.atleast_1d(np.asarray(omega, dtype=float)))
    h = np.ones(zinv.shape, complex)
    for b0, b1, b2, a1, a2 in sos:
        h = h * (b0 + zinv * (b1 + zinv * b2)) / (1.0 + zinv * (a1 + zinv * a2))
    return h


def _sections(zeros, poles, k: float) -> np.ndarray:
    """Zeros and poles (in the ``1 - r z^-1`` sense) paired into ``(n, 5)`` sections."""
    zeros = np.asarray(zeros, complex)
    poles = np.asarray(poles, complex)
    n = max(zeros.size, poles.size)
    n += n % 2
    zeros = np.concatenate([zeros, np.zeros(n - zeros.size)])
    poles = np.concatenate([poles, np.zeros(n - poles.size)])
    if n == 0:
        return np.zeros((0, 5))
    sos = signal.zpk2sos(zeros, poles, k, pairing="nearest")
    return np.column_stack([sos[:, 0:3], sos[:, 4:6]]) / sos[:, 3:4]


def _fold_fir(sos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(fir, sections)``: the sections without poles (``a1 = a2 = 0``) multiplied into one
    FIR, the others kept."""
    fir = np.ones(1)
    keep = []
    for row in sos:
        if row[3] == 0.0 and row[4] == 0.0:
            fir = np.convolve(fir, np.trim_zeros(row[:3], "b"))
        else:
            keep.append(row)
    return fir, np.asarray(keep, float).reshape(-1, 5)


def _split_gain(sos: np.ndarray) -> tuple[float, np.ndarray]:
    """The cascade's gain moved out of its sections: each numerator scaled to unit peak
    magnitude on the unit circle, so no section amplifies its input by more than its poles
    do (the gain is applied once, by the FIR)."""
    if sos.shape[0] == 0:
        return 1.0, sos
    k = 1.0
    out = sos.copy()
    zinv = np.exp(-1j * _GRID)
    for j, (b0, b1, b2, _, _) in enumerate(sos):
        peak = float(np.max(np.abs(b0 + zinv * (b1 + zinv * b2))))
        if peak > 0:
            out[j, :3] /= peak
            k *= peak
    return k, out


def mergeable(stage, *, variable: bool = False) -> bool:
    """Whether ``stage`` may join its neighbours in one pole-zero cascade: a time-invariant
    filter (constant gain, fixed numerator) that is IIR or a short (<= 3-tap) FIR.

    Parameters
    ----------
    stage : synth.harness.Stage
    variable : bool
        Its numerator is ``F(z,d)``.
    """
    return (stage.kind == "filter" and not variable and not stage.is_scheduled
            and (stage.a.size > 1 or stage.b.size <= 3))


def _factors(stage):
    """``(zeros, poles, k, lead)``: ``b/a = k z^-lead prod(1 - z_i z^-1)/prod(1 - p_i z^-1)``."""
    if stage.factors is not None:
        z, p, k = stage.factors
        return np.asarray(z, complex), np.asarray(p, complex), float(k), 0
    lead = int(np.argmax(stage.b != 0))
    b = stage.b[lead:]
    return np.roots(b).astype(complex), np.roots(stage.a).astype(complex), float(b[0]), lead


def merge_stages(stages):
    """Adjacent time-invariant filter stages as one stage kept in factors: the union of
    their zeros and poles, the product of their gains, the sum of their delays.  In exact
    arithmetic the same map; paired into sections across the stages, the zeros of a plant
    inverse near ``z = 1`` meet the low-pass poles they would otherwise amplify the rounding
    of (a ZPETC inverse after a Butterworth).

    Parameters
    ----------
    stages : sequence of synth.harness.Stage
        Filters for which :func:`mergeable` holds.

    Examples
    --------
    >>> from synth.harness import Stage
    >>> s = merge_stages([Stage.filter([1.0, -0.5], delay=2), Stage.filter([2.0], [1.0, -0.9])])
    >>> s.delay, abs(s.factors[0]).tolist(), abs(s.factors[1]).tolist(), s.factors[2]
    (2, [0.5], [0.9], 2.0)
    """
    from ..harness import Stage

    zs, ps, k, delay = [], [], 1.0, 0
    for st in stages:
        z, p, kk, lead = _factors(st)
        zs.append(z)
        ps.append(p)
        k *= kk * st.gain
        delay += st.delay + lead
    return Stage.from_factors("filter", np.concatenate(zs), np.concatenate(ps), k, delay=delay)


def realise_stage(stage, *, variable: bool = False, where: str = "stage",
                  reference=None, factor=None) -> Realisation:
    """The structure that runs ``stage`` in the exported engine (see the module docstring).

    Parameters
    ----------
    stage : synth.harness.Stage
        The stage as the harness simulates it.
    variable : bool, default False
        Its numerator is ``F(z,d)`` (re-evaluated at run time), so it stays an FIR.
    where : str
        The stage's name, for errors.
    reference : callable, optional
        ``omega -> response`` (without the gain) the realisation must reproduce; default the
        stage's own.
    factor : tuple of array_like, optional
        ``(taps, b_fixed)``: the numerator is ``conv(taps, b_fixed)`` with ``taps`` the
        variable part (``F(z,d)`` at the chain's ``d``) and ``b_fixed`` fixed; the FIR runs
        ``taps`` and the zeros of ``b_fixed`` are paired with the poles in sections.

    Raises
    ------
    ValueError
        The realisation's response does not reproduce the stage's (the message names
        ``where`` and the relative error).

    Examples
    --------
    A second-order Butterworth low-pass at 1 kHz, 100 kHz rate: one section.

    >>> from scipy import signal
    >>> from synth.harness import Stage
    >>> b, a = signal.butter(2, 1e3, fs=1e5)
    >>> r = realise_stage(Stage.filter(b, a))
    >>> r.method, r.n_sections
    ('sos', 1)
    """
    b, a = stage.b, stage.a
    if a.size == 1:
        r = Realisation(stage.kind, stage.delay, b.copy(), np.zeros((0, 5)), "fir",
                        "no poles: a direct-form FIR on the ring buffer")
    elif factor is not None:
        taps, b_fixed = (np.asarray(v, float) for v in factor)
        lead = int(np.argmax(b_fixed != 0))
        zeros, poles = np.roots(b_fixed[lead:]), np.roots(a)
        rest, sos = _fold_fir(_sections(zeros, poles, 1.0))
        gain, sos = _split_gain(sos)
        ff = gain * float(b_fixed[lead]) * np.concatenate([np.zeros(lead), rest])
        r = Realisation(stage.kind, stage.delay, np.convolve(taps, ff), sos, "fir+sos",
                        f"its numerator is F(z,d) times a fixed {b_fixed.size}-tap FIR, over "
                        f"poles near z = 1 (max |p| = {np.max(np.abs(poles)):.6f}): the fixed "
                        f"FIR's zeros nearest the {poles.size} poles paired with them in "
                        f"{sos.shape[0]} sections (direct form II transposed), F(z,d) and the "
                        "other zeros one FIR", fir_factor=ff)
    elif variable or (b.size > a.size and stage.factors is None):
        why = ("its numerator F(z,d) changes with d" if variable else
               f"its {b.size}-tap numerator is longer than its denominator")
        poles = np.roots(a)
        r = Realisation(stage.kind, stage.delay, b.copy(), _sections([], poles, 1.0),
                        "fir+sos", f"{why}: the numerator as an FIR, the {poles.size} poles "
                        "as all-pole sections in direct form II transposed")
    else:
        zeros, poles, k, lead = _factors(stage)
        src = "its factors" if stage.factors is not None else "the roots of b and a"
        rest, sos = _fold_fir(_sections(zeros, poles, k))
        gain, sos = _split_gain(sos)
        fir = np.concatenate([np.zeros(lead), gain * rest])
        r = Realisation(stage.kind, stage.delay, fir, sos, "sos",
                        f"{len(np.atleast_1d(poles))} poles (max |p| = "
                        f"{np.max(np.abs(poles)):.6f}) paired with their nearest zeros from "
                        f"{src} into {sos.shape[0]} sections, direct form II transposed (the "
                        f"zeros left without a pole: a {fir.size}-tap FIR in front)")
    _check(stage, r, where, reference)
    return r


def _check(stage, r: Realisation, where: str, reference) -> None:
    ref = stage._open(_GRID, 1.0) if reference is None else reference(_GRID)
    got = r.response(_GRID)
    err = float(np.max(np.abs(got - ref)) / max(np.max(np.abs(ref)), 1e-300))
    if not err <= RESPONSE_RTOL:
        raise ValueError(f"{where}: its {r.method} realisation does not reproduce the stage "
                         f"(relative response error {err:.1e} > {RESPONSE_RTOL:g})")
