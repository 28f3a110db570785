"""What a ``vfd`` design exports: coefficient tables and the RC paths of its schemes.

:func:`export_tables` gives the Farrow matrix ``G`` of ``F(z, d)``, the low-pass ``q`` and the
ZPETC inverse ``C_i`` (Li et al. [1]_ eq. 2-3, 17-18); :func:`rc_chains` the plug-in RC path
of FDFRC, LIFRC and RC at one scan rate (:class:`synth.export.rc_chain.RCChain`, for the C export).
Both read the setup of the design's problem and the designed values (the contract's
:func:`synth.tasks.runner.export_tables` and :func:`~synth.tasks.runner.rc_chains` make
them from a stored design).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np

from ...export.rc_chain import FarrowProduct, RCChain
from .schemes import scheme_filter
from .setup import Setup

__all__ = ["export_tables", "rc_chains"]


def export_tables(st: Setup, values: dict) -> tuple[dict, dict]:
    """Tables ``G`` (L x (K+1)), ``q_taps``, ``ci_b``, ``ci_a`` and the delays as metadata.

    Parameters
    ----------
    st : Setup
        The setup of the design's problem (``q_taps``, ``C_i``, ``fs``, ``kc``).
    values : dict
        The designed values (``G``, ``n1``; plain JSON types from a stored design).

    Returns
    -------
    tables : dict
        ``{name: ndarray}``.
    meta : dict
        ``fs_hz``, ``n1``, ``m``, ``kc``, a ``note`` on the loop and ``table_notes``.
    """
    inv = st.inverse
    tables = {"G": np.asarray(values["G"], dtype=float),
              "q_taps": np.asarray(st.spec.q_taps, float),
              "ci_b": np.asarray(inv.b, float), "ci_a": np.asarray(inv.a, float)}
    meta = {"fs_hz": st.fs_hz, "n1": values["n1"], "m": inv.m, "kc": st.kc,
            "note": "f_n(d) = sum_k G[n - n1][k] d^k; FDFRC: N~ = floor(fs/f_d), d = fs/f_d - N~; "
                    "RC path kc z^-(N~ + n1 - m) f(z) C_i(z) / (1 - z^-(N~ + n1) f(z)) "
                    "(seed 000 Fig. 1, eq. 18)",
            "table_notes": {
                "G": "g(n, k) of F(z, d) = sum_n sum_k g(n, k) d^k z^-n, rows n = n1..n2, "
                     "columns k = 0..K (seed 000 eq. 2-3), designed by eq. (6)-(16)",
                "q_taps": "zero-phase low-pass q(z) of RC and LIFRC, taps n = -(L-1)/2.. "
                          "(seed 000 Table I)",
                "ci_b": "numerator of C_i, the ZPETC inverse of T (seed 000 eq. 17-18), "
                        "powers of z^-1; z^m C_i T = B_u B_f / beta^2 (eq. 22)",
                "ci_a": "denominator of C_i (seed 000 eq. 17-18), powers of z^-1"}}
    return tables, meta


def _scan(spec, scan_hz):
    """``scan_hz``, or the first of ``[evaluation] scan_hz`` (ValueError naming the key)."""
    if scan_hz is not None:
        return float(scan_hz)
    ev = spec.evaluation
    if not ev or not ev.get("scan_hz"):
        raise ValueError("scan_hz: the problem has no [evaluation] scan_hz; pass scan_hz")
    return float(ev["scan_hz"][0])


def rc_chains(st: Setup, values: dict, *, scan_hz: float | None = None,
              n: int | None = None) -> dict:
    """The RC paths of FDFRC, LIFRC and RC at ``scan_hz`` (:class:`synth.export.rc_chain.RCChain`).

    The loops are :meth:`Setup.plugin_loop` of the design, the ones the evaluation
    simulates; FDFRC's two stages carry F(z,d) as Farrow matrices (``G`` and ``G``
    convolved with ``C_i``'s numerator) so the exported C sets ``d`` at run time.

    Parameters
    ----------
    st : Setup
        The setup of the design's problem.
    values : dict
        The designed values (``G``; plain JSON types from a stored design).
    scan_hz : float, optional
        Default: the first ``[evaluation] scan_hz``.
    n : int, optional
        Unused (no scheme of this task has a gain schedule).

    Returns
    -------
    dict
        ``{"FDFRC": RCChain, "LIFRC": ..., "RC": ...}`` (FDFRC only when ``G`` was found).
    """
    del n
    spec, v = st.spec, values
    scan = _scan(spec, scan_hz)
    G = None if v.get("G") is None else np.asarray(v["G"], dtype=float)
    inv = st.inverse
    out = {}
    for name in ("FDFRC", "LIFRC", "RC"):
        if name == "FDFRC" and G is None:
            continue
        filt = scheme_filter(name, spec.fs_hz / scan, q_taps=spec.q_taps, G=G,
                             n1_vfd=spec.filter.n1, lagrange_order=spec.lagrange_order)
        f_note = {"FDFRC": "F(z,d) = sum_n sum_k G[n][k] d^k z^-n (seed 000 eq. 2-3)",
                  "LIFRC": "F = L(z,d) q(z), Lagrange (seed 000 eq. 24-25)",
                  "RC": "F = q(z), the zero-phase low-pass"}[name]
        farrow = {} if name != "FDFRC" else {("rc", 0): G,
                                             ("rc", 1): FarrowProduct(G, inv.b)}
        products = {} if name == "FDFRC" else {("rc", 1): (filt.taps, inv.b)}
        out[name] = RCChain(
            scheme=name, loop=st.plugin_loop(filt), scan_hz=scan, n_tilde=filt.delay,
            d=filt.d, m=inv.m, farrow=farrow, products=products,
            notes={("rc", 0): f"internal model 1/(1 - F z^-N~), {f_note} (seed 000 Fig. 1)",
                   ("rc", 1): f"kc z^m C_i F z^-N~: C_i the ZPETC of T (seed 000 eq. 17-18), "
                              f"kc = {st.kc:g}"},
            equation="L = kc z^m C_i F z^-N~ / (1 - F z^-N~) (seed 000 Fig. 1, eq. 19)")
    return out
