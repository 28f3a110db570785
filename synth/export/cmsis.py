"""The exported loop's biquad cascades in CMSIS-DSP's layout (``--cmsis``).

For a target that runs its filters with Arm's CMSIS-DSP library, ``<prefix>_cmsis.h`` holds,
for every stage with sections, the cascade's coefficients in the order its biquad functions
take them (CMSIS-DSP documentation, "Biquad Cascade IIR Filters Using a Direct Form II
Transposed Structure" and "... Using Direct Form I Structure", the ``pCoeffs`` arrays of
``arm_biquad_cascade_df2T_init_f32`` and ``arm_biquad_cascade_df1_init_q31``):

* ``{b10, b11, b12, a11, a12, b20, ...}``, five per section, first section first;
* the feedback coefficients with CMSIS-DSP's sign: its sections compute
  ``y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2] + a1 y[n-1] + a2 y[n-2]``, so its ``a1, a2`` are
  the negated ``a1, a2`` of ``1 + a1 z^-1 + a2 z^-2``;
* q31 (``arm_biquad_cascade_df1_q31``): Q31 words of the coefficients scaled by
  ``2^-postShift``, ``postShift`` the smallest shift that brings every coefficient of the
  cascade into ``[-1, 1)``; the function shifts its 2.62 accumulator left by ``postShift``
  and keeps the high word (rounding toward minus infinity).

The stage's FIR taps (one gain for a pole-zero cascade) stay outside: apply them before the
cascade, as the engine does.  The engine itself does not call CMSIS-DSP.
"""

from __future__ import annotations

import numpy as np

from .loop import c_number

__all__ = ["cmsis_coefficients", "render_cmsis", "df2t_f32", "df1_q31"]


def cmsis_coefficients(sos, numeric: str):
    """``(coeffs, post_shift)`` of a cascade in CMSIS-DSP's layout (see the module docstring).

    Parameters
    ----------
    sos : array_like, shape (n, 5)
        ``b0, b1, b2, a1, a2`` per section (our sign).
    numeric : {"float32", "q31"}

    Examples
    --------
    >>> cmsis_coefficients([[0.5, 0.25, 0.0, -1.5, 0.5625]], "float32")[0].tolist()
    [0.5, 0.25, 0.0, 1.5, -0.5625]
    >>> words, shift = cmsis_coefficients([[0.5, 0.25, 0.0, -1.5, 0.5625]], "q31")
    >>> shift, words.tolist()
    (1, [536870912, 268435456, 0, 1610612736, -603979776])
    """
    c = np.asarray(sos, float).reshape(-1, 5) * np.array([1.0, 1.0, 1.0, -1.0, -1.0])
    if numeric == "float32":
        return c.ravel().astype(np.float32), 0
    if numeric != "q31":
        raise ValueError(f"numeric: expected 'float32' or 'q31', got {numeric!r}")
    peak = float(np.max(np.abs(c), initial=0.0))
    shift = 0
    while peak * 2.0 ** -shift >= 1.0 - 2.0 ** -31:
        shift += 1
    words = np.clip(np.round(c.ravel() * 2.0 ** (31 - shift)), -2 ** 31, 2 ** 31 - 1)
    return words.astype(np.int64), shift


def df2t_f32(coeffs, x) -> np.ndarray:
    """``arm_biquad_cascade_df2T_f32``'s recurrence in float32 (the documented equations
    ``y = b0 x + d1; d1 = b1 x + a1 y + d2; d2 = b2 x + a2 y``), for tests.

    Parameters
    ----------
    coeffs : array_like
        The ``pCoeffs`` array.
    x : array_like
        The input.
    """
    c = np.asarray(coeffs, np.float32).reshape(-1, 5)
    y = np.asarray(x, np.float32).copy()
    for b0, b1, b2, a1, a2 in c:
        d1 = d2 = np.float32(0)
        out = np.empty_like(y)
        for n, xn in enumerate(y):
            yn = b0 * xn + d1
            d1 = b1 * xn + a1 * yn + d2
            d2 = b2 * xn + a2 * yn
            out[n] = yn
        y = out
    return y


def df1_q31(coeffs, post_shift: int, x) -> np.ndarray:
    """``arm_biquad_cascade_df1_q31``'s recurrence on Q31 words (its documented 2.62
    accumulator, shifted by ``post_shift`` and truncated to the high word), for tests.

    Parameters
    ----------
    coeffs : array_like of int
        The ``pCoeffs`` words.
    post_shift : int
    x : array_like of int
        Q31 input words.
    """
    c = [[int(v) for v in row] for row in np.asarray(coeffs, np.int64).reshape(-1, 5)]
    y = [int(v) for v in np.asarray(x, np.int64)]
    for b0, b1, b2, a1, a2 in c:
        x1 = x2 = y1 = y2 = 0
        out = []
        for xn in y:
            acc = b0 * xn + b1 * x1 + b2 * x2 + a1 * y1 + a2 * y2
            yn = acc >> (31 - post_shift)
            x2, x1, y2, y1 = x1, xn, y1, yn
            out.append(yn)
        y = out
    return np.asarray(y, np.int64)


def render_cmsis(program, target, lo: str, up: str, *, title: str) -> str:
    """The text of ``<prefix>_cmsis.h``.

    Parameters
    ----------
    program : synth.export.program.Program
    target : synth.export.numeric.Target
    lo, up : str
        The prefix in lower and upper case.
    title : str
    """
    numeric = target.fmt.name
    fn = ("arm_biquad_cascade_df2T_init_f32 / arm_biquad_cascade_df2T_f32" if numeric ==
          "float32" else "arm_biquad_cascade_df1_init_q31 / arm_biquad_cascade_df1_q31")
    state = 2 if numeric == "float32" else 4
    ctype = "float32_t" if numeric == "float32" else "q31_t"
    lines = [f"/* {lo}_cmsis.h -- {title}: the biquad cascades of the exported loop in",
             f" * CMSIS-DSP's layout, for {fn}",
             " * ({b10, b11, b12, a11, a12, ...}, feedback coefficients negated: CMSIS-DSP adds",
             f" * a1 y[n-1] + a2 y[n-2]).  State arrays: {state} values per section.",
             " * Each stage's FIR taps (its gain) are applied before its cascade, as in the",
             " * engine; include arm_math.h before this header.  Generated by synth. */",
             f"#ifndef {up}_CMSIS_H", f"#define {up}_CMSIS_H", ""]
    sos = target.rounded["sos"] if numeric == "float32" else program.sos
    st = program.stages
    for k in range(program.n_stages):
        n = int(st["nsec"][k])
        if n == 0:
            continue
        c0 = int(st["sec_off"][k])
        words, shift = cmsis_coefficients(sos[c0:c0 + 5 * n], numeric)
        lines += [f"/* stage {k}: {program.names[k]} */",
                  f"#define {up}_S{k}_NUM_STAGES {n}"]
        if numeric == "q31":
            lines.append(f"#define {up}_S{k}_POST_SHIFT {shift}")
        vals = ", ".join(c_number(v, numeric) for v in words)
        lines += [f"static const {ctype} {lo}_s{k}_cmsis_coeffs[{5 * n}] = {{{vals}}};", ""]
    return "\n".join(lines + [f"#endif /* {up}_CMSIS_H */", ""])
