"""Shared section parsers: the plant and PI-controller tables several tasks read.

Each parser takes the :class:`~synth.reader.Reader` of one section, returns the typed
object, and calls :meth:`~synth.reader.Reader.finish` where the section is complete.
Task spec modules (``synth.tasks.*.spec``) import them; they know the domain (plants,
controllers), not the file format (:mod:`synth.reader`) or problem loading
(:mod:`synth.problem`).

Examples
--------
>>> from synth.reader import Reader
>>> r = Reader({"kind": "continuous", "num": [2.17e6], "den": [1, 144, 1.96e7]}, "<dict>")
>>> type(parse_plant(r)).__name__
'ContinuousTF'
>>> parse_pi(Reader({"kp": 0.1, "ki": 6000}, "<dict>", "controller"))
(0.1, 6000.0)
"""

from __future__ import annotations

import numpy as np

from .lti import ContinuousTF, DiscreteTF
from .reader import Reader

__all__ = ["parse_pi", "parse_plant"]


def parse_plant(r: Reader, *, fs_hz: float | None = None) -> DiscreteTF | ContinuousTF:
    """Parse a plant table.

    Accepted forms (``kind`` selects discrete or continuous time)::

        # factored, as seeds 000 eq. (26) and 001 eq. (22) print it
        kind = "discrete"; fs_hz = 50e3; gain = -1.3906e-4; delay = 1
        num_factors = [[1, 2.1708, 2.196], ...]; den_factors = [[1, -0.2944, 0.2061], ...]
        # flat, descending powers of z
        kind = "discrete"; fs_hz = 50e3; num = [...]; den = [...]; delay = 0
        # continuous, descending powers of s (seed 003 eq. 3)
        kind = "continuous"; num = [2.17e6]; den = [1, 144, 1.96e7]

    ``fs_hz`` may come from the caller (an enclosing table) instead of the plant table.
    """
    kind = r.str("kind", choices=("discrete", "continuous"))
    if kind == "continuous":
        num = r.floats("num")
        den = r.floats("den")
        if not np.any(den):
            raise r.error("den", "expected a non-zero polynomial, got all zeros")
        if len(np.trim_zeros(num, "f")) > len(np.trim_zeros(den, "f")):
            raise r.error("num", f"improper plant: num has degree {len(num) - 1} > den degree "
                                 f"{len(den) - 1}")
        r.finish()
        return ContinuousTF(num, den)
    fs = r.float("fs_hz", positive=True) if fs_hz is None or r.has("fs_hz") else fs_hz
    delay = r.int("delay", 0, min=0)
    factored = r.has("num_factors") or r.has("den_factors") or r.has("gain")
    flat = r.has("num") or r.has("den")
    if factored and flat:
        raise r.error(None, "give either gain/num_factors/den_factors or num/den, not both")
    if factored:
        gain = r.float("gain")
        nf = r.matrix("num_factors", [], ragged=True)
        df = r.matrix("den_factors", [], ragged=True)
        plant = DiscreteTF.from_factors(gain, nf, df, fs, delay=delay)
    else:
        num = r.floats("num")
        den = r.floats("den")
        if not np.any(den):
            raise r.error("den", "expected a non-zero polynomial, got all zeros")
        den = np.concatenate([den, np.zeros(delay)])
        plant = DiscreteTF(num, den, fs)
    if plant.relative_degree < 0:
        raise r.error(None, f"improper plant: relative degree {plant.relative_degree} < 0")
    r.finish()
    return plant


def parse_pi(r: Reader) -> tuple[float, float]:
    """``kp``, ``ki`` of ``C(z) = kp + ki Ts/(z - 1)`` (seed 000 Table I, seed 001 Sec. III-C)."""
    kp = r.float("kp")
    ki = r.float("ki", nonneg=True)
    return kp, ki
