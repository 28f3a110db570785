"""Closed-loop time simulation of a :class:`~synth.harness.plugin_loop.PluginLoop`.

A per-sample kernel compiled with numba (``@njit(cache=True)``).  Every delay
is a ring buffer: a stage with delay ``D`` and numerator length ``n_b`` keeps
the last ``D + n_b`` samples of its buffered signal (its input for a
``filter``, its output for a ``loop``), so ``z^-N`` is never a polynomial.
The stage list is packed into flat integer/float arrays for numba.

Order of operations in sample ``k`` (all states zero at ``k = 0``)::

    y(k)     = C_P x_P(k)                         (plant strictly proper)
    y_out    = y + d_out(k);  y_m = y_out + noise(k);  e_m = r(k) - y_m
    m        = M[u_t](k)        (needs only u_t(k-1), ...: M strictly causal)
    u_rc     = L[E[e_m] + m](k)
    r_c      = r(k) + u_rc          (inject="reference")  or  r(k)
    u        = C_K x_K + D_K [r_c, y_m]
    u_t      = u + u_rc             (inject="plant_input") or  u
    v        = H[u_t + d_in](k)     (identity without hysteresis)
    x_P(k+1) = A_P x_P + B_P v;   x_K(k+1) = A_K x_K + B_K [r_c, y_m]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .hysteresis import ColemanHodgdon, coleman_hodgdon_step
from .plugin_loop import PluginLoop
from .stages import as_chain
from .statespace import StateSpace

__all__ = ["SimResult", "filter_chain", "simulate"]

_FILTER, _LOOP = 0, 1


@dataclass(frozen=True)
class SimResult:
    """Signals of one closed-loop simulation (each of length ``len(r)``).

    Attributes
    ----------
    e : ndarray
        True tracking error ``r - y_out`` (without measurement noise).
    y : ndarray
        Output ``y_out = y + d_out``.
    u : ndarray
        Total plant input ``u_t`` (controller + plant-input RC), before
        ``d_in`` and hysteresis.
    u_rc : ndarray
        RC path output.
    v : ndarray
        Signal entering the linear plant, ``H[u_t + d_in]``.
    e_measured : ndarray
        Error seen by the controller, ``r - (y_out + noise)``.
    """

    e: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_rc: np.ndarray
    v: np.ndarray
    e_measured: np.ndarray


# --------------------------------------------------------------------------------------------
# packing
# --------------------------------------------------------------------------------------------


class _Packed:
    """The three chains M, E, L packed into flat arrays (in that order)."""

    def __init__(self, loop: PluginLoop, n: int):
        chains = [(loop.rc_feedback or ()) if loop.has_rc else (),
                  loop.rc_input if loop.has_rc else (), loop.rc]
        stages = [s for ch in chains for s in ch]
        ns = len(stages)
        self.n_m, self.n_e = len(chains[0]), len(chains[1])
        names = ["rc_feedback"] * self.n_m + ["rc_input"] * self.n_e + ["rc"] * len(chains[2])
        self.kind = np.zeros(ns, dtype=np.int64)
        self.delay = np.zeros(ns, dtype=np.int64)
        self.nb = np.zeros(ns, dtype=np.int64)
        self.na = np.zeros(ns, dtype=np.int64)
        self.b_off = np.zeros(ns, dtype=np.int64)
        self.a_off = np.zeros(ns, dtype=np.int64)
        self.buf_off = np.zeros(ns, dtype=np.int64)
        self.buf_len = np.zeros(ns, dtype=np.int64)
        self.vh_off = np.zeros(ns, dtype=np.int64)
        self.gain_const = np.zeros(ns)
        self.gain_row = -np.ones(ns, dtype=np.int64)
        coef, sched = [], []
        c_pos = buf_pos = vh_pos = 0
        for i, s in enumerate(stages):
            self.kind[i] = _FILTER if s.kind == "filter" else _LOOP
            self.delay[i] = s.delay
            self.nb[i], self.na[i] = s.b.size, s.a.size
            self.b_off[i] = c_pos
            coef.append(s.b)
            c_pos += s.b.size
            self.a_off[i] = c_pos
            coef.append(s.a)
            c_pos += s.a.size
            self.buf_off[i] = buf_pos
            self.buf_len[i] = s.delay + s.b.size
            buf_pos += self.buf_len[i]
            self.vh_off[i] = vh_pos
            vh_pos += max(s.a.size - 1, 0)
            if s.is_scheduled:
                if s.gain.size != n:
                    raise ValueError(
                        f"{names[i]} stage gain schedule: expected length len(r) = {n}, "
                        f"got {s.gain.size}"
                    )
                self.gain_row[i] = len(sched)
                sched.append(s.gain)
            else:
                self.gain_const[i] = s.gain
        self.coef = np.concatenate(coef) if coef else np.zeros(1)
        self.buf_size = max(buf_pos, 1)
        self.vh_size = max(vh_pos, 1)
        self.sched = np.vstack(sched) if sched else np.zeros((0, n))


# --------------------------------------------------------------------------------------------
# kernel
# --------------------------------------------------------------------------------------------


# Reassociation and contraction (FMA) only: no "nnan"/"ninf", so a diverging loop still
# produces inf/nan instead of undefined behaviour.
_FASTMATH = {"reassoc", "contract"}


@njit(cache=True, fastmath=_FASTMATH)
def _kernel(r, d_in, d_out, noise, ap, bp, cp, ak, bk, ck, dk, inject_ref, n_m, n_e, kind, delay,
            nb, na, b_off, a_off, coef, buf_off, buf_len, vh_off, gain_const, gain_row, sched,
            buf_size, vh_size, has_hyst, h_alpha, h_b, h_k, h_v0, h_d0,
            out_e, out_y, out_u, out_urc, out_v, out_em):
    # Stages are packed in the order M, E, L (the feedback chain first: its output at k
    # needs only u_t up to k-1).  Each sample runs in two passes over the stages:
    #   1. "past" accumulators, from the ring buffers only (independent of this sample's
    #      signals, so the CPU overlaps them with the plant output);
    #   2. along the chain, adding the current input where a stage has one (filter, D = 0).
    # The stage code is written out here rather than in a helper: passing ~20 arrays to a
    # helper costs reference-count traffic per call (measured: 10x slower).
    n = r.size
    n_p = ap.shape[0]
    n_k = ak.shape[0]
    xp = np.zeros(n_p)
    xp_new = np.zeros(n_p)
    xk = np.zeros(n_k)
    xk_new = np.zeros(n_k)
    ns = kind.size
    buf = np.zeros(buf_size)
    vh = np.zeros(vh_size)
    past = np.zeros(ns)
    head = np.zeros(ns, dtype=np.int64)
    start_l = n_m + n_e
    has_rc = ns > start_l
    dkr = dk[0]
    dky = dk[1]
    v_prev = h_v0
    d_h = h_d0
    for k in range(n):
        # pass 1: what every stage owes to its past
        for s in range(ns):
            off = buf_off[s]
            ln = buf_len[s]
            d_s = delay[s]
            acc = 0.0
            i0 = 1 if d_s == 0 else 0  # the lag-0 tap of a D = 0 filter waits for pass 2
            idx = head[s] - d_s - i0
            if idx < 0:
                idx += ln
            bo = b_off[s]
            for i in range(i0, nb[s]):
                acc += coef[bo + i] * buf[off + idx]
                idx -= 1
                if idx < 0:
                    idx += ln
            n_a = na[s]
            if n_a > 1:
                ao = a_off[s]
                vo = vh_off[s]
                for j in range(1, n_a):
                    acc -= coef[ao + j] * vh[vo + j - 1]
            past[s] = acc
        # plant output and error
        y = 0.0
        for i in range(n_p):
            y += cp[i] * xp[i]
        y_out = y + d_out[k]
        y_m = y_out + noise[k]
        e_m = r[k] - y_m
        # pass 2: the RC chains
        w = 0.0
        if has_rc:
            m = 0.0
            val = 0.0
            for s in range(ns):
                if s == n_m:
                    m = val
                    val = e_m
                if s == start_l:
                    val = val + m
                off = buf_off[s]
                h = head[s]
                acc = past[s]
                if kind[s] == _FILTER:
                    if delay[s] == 0:
                        acc += coef[b_off[s]] * val
                    # the first M stage (delay >= 1) gets u_t(k) written below
                    if s != 0 or n_m == 0:
                        buf[off + h] = val
                    out = acc
                else:
                    out = val  # loop: y = x + g v, v from the past only (D >= 1)
                row = gain_row[s]
                g = gain_const[s] if row < 0 else sched[row, k]
                if kind[s] == _FILTER:
                    val = g * out
                else:
                    val = out + g * acc
                    buf[off + h] = val
                n_a = na[s]
                if n_a > 1:
                    vo = vh_off[s]
                    for j in range(n_a - 2, 0, -1):
                        vh[vo + j] = vh[vo + j - 1]
                    vh[vo] = acc
            w = val
        if inject_ref:
            r_c = r[k] + w
        else:
            r_c = r[k]
        u = dkr * r_c + dky * y_m
        for i in range(n_k):
            u += ck[i] * xk[i]
        if inject_ref:
            u_t = u
        else:
            u_t = u + w
        if has_rc and n_m > 0:
            buf[buf_off[0] + head[0]] = u_t
        vin = u_t + d_in[k]
        if has_hyst:
            v, d_h = coleman_hodgdon_step(vin, v_prev, d_h, h_alpha, h_b, h_k)
            v_prev = vin
        else:
            v = vin
        # state updates (the A x part first: off the critical path through v)
        for i in range(n_p):
            acc = 0.0
            for j in range(n_p):
                acc += ap[i, j] * xp[j]
            xp_new[i] = acc + bp[i] * v
        for i in range(n_k):
            acc = 0.0
            for j in range(n_k):
                acc += ak[i, j] * xk[j]
            xk_new[i] = acc + bk[i, 0] * r_c + bk[i, 1] * y_m
        xp, xp_new = xp_new, xp
        xk, xk_new = xk_new, xk
        for s in range(ns):
            hs = head[s] + 1
            if hs == buf_len[s]:
                hs = 0
            head[s] = hs
        out_e[k] = r[k] - y_out
        out_y[k] = y_out
        out_u[k] = u_t
        out_urc[k] = w
        out_v[k] = v
        out_em[k] = e_m


# --------------------------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------------------------


def _signal(x, n, name) -> np.ndarray:
    if x is None:
        return np.zeros(n)
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.ndim != 1 or arr.size != n:
        raise ValueError(f"{name}: expected a scalar or an array of length len(r) = {n}, "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values")
    return np.ascontiguousarray(arr)


def simulate(loop: PluginLoop, r, *, d_in=None, d_out=None, noise=None,
             hysteresis: ColemanHodgdon | None = None) -> SimResult:
    """Simulate the closed loop for a reference ``r`` (zero initial state).

    Parameters
    ----------
    loop : PluginLoop
    r : array_like
        Reference, 1-D.
    d_in, d_out, noise : array_like or float, optional
        Input disturbance (added to ``u_t`` before the hysteresis), output
        disturbance (added to ``y``), measurement noise (added to the measured
        output only).  Scalars are held constant; arrays must have ``len(r)``.
    hysteresis : ColemanHodgdon, optional
        Operator between the plant input and the linear plant (C.-X. Li et al. (2015) [1]_
        Fig. 1).

    Returns
    -------
    SimResult

    Raises
    ------
    ValueError
        Mismatched lengths, non-finite signals, a gain schedule of the wrong length.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3))
    >>> res = simulate(loop, np.ones(2000))
    >>> bool(abs(res.e[-1]) < 1e-6)      # integral action: zero step error
    True
    """
    if not isinstance(loop, PluginLoop):
        raise ValueError(f"loop: expected a PluginLoop, got {type(loop).__name__}")
    r = np.asarray(r, dtype=float)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"r: expected a non-empty 1-D reference, got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("r: expected finite values")
    r = np.ascontiguousarray(r)
    n = r.size
    d_in = _signal(d_in, n, "d_in")
    d_out = _signal(d_out, n, "d_out")
    noise = _signal(noise, n, "noise")
    if hysteresis is not None and not isinstance(hysteresis, ColemanHodgdon):
        raise ValueError(f"hysteresis: expected a ColemanHodgdon operator, got "
                         f"{type(hysteresis).__name__}")
    pk = _Packed(loop, n)
    p, c = loop.plant, loop.controller
    ap = np.ascontiguousarray(p.A)
    bp = np.ascontiguousarray(p.B[:, 0])
    cp = np.ascontiguousarray(p.C[0])
    ak = np.ascontiguousarray(c.A)
    bk = np.ascontiguousarray(c.B)
    ck = np.ascontiguousarray(c.C[0])
    dk = np.ascontiguousarray(c.D[0])
    h = hysteresis
    hyst = (True, h.alpha, h.b, h.k, h.v0, h.w0 - h.k * h.v0) if h is not None else \
        (False, 1.0, 1.0, 1.0, 0.0, 0.0)
    outs = [np.empty(n) for _ in range(6)]
    _kernel(r, d_in, d_out, noise, ap, bp, cp, ak, bk, ck, dk, loop.inject == "reference",
            pk.n_m, pk.n_e, pk.kind, pk.delay, pk.nb, pk.na, pk.b_off, pk.a_off, pk.coef,
            pk.buf_off, pk.buf_len, pk.vh_off, pk.gain_const, pk.gain_row, pk.sched, pk.buf_size,
            pk.vh_size, *hyst, *outs)
    return SimResult(*outs)



def filter_chain(stages, x) -> np.ndarray:
    """Run a chain of :class:`~synth.harness.stages.Stage` open loop on ``x``.

    Uses the closed-loop kernel itself (a plant with zero output and a
    controller with zero output), so it exercises exactly the ring buffers and
    gain schedules of :func:`simulate`.

    Parameters
    ----------
    stages : Stage or sequence of Stage
        The chain (at least one stage).
    x : array_like
        1-D input.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.harness import Stage
    >>> filter_chain([Stage.filter(delay=2)], [1.0, 0.0, 0.0, 0.0]).tolist()
    [0.0, 0.0, 1.0, 0.0]
    """
    chain = as_chain(stages, "stages")
    if not chain:
        raise ValueError("stages: expected at least one Stage")
    zero_plant = StateSpace([[0.0]], [[0.0]], [[0.0]], [[0.0]])
    zero_ctrl = StateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[0.0, 0.0]])
    loop = PluginLoop(zero_plant, zero_ctrl, rc=chain, inject="plant_input")
    return simulate(loop, x).u_rc
