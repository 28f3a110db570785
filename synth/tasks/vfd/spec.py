"""Problem-file sections of the ``vfd`` task (seed 000) and their typed form."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...harness.steady_state import sample_period
from ...lti import DiscreteTF
from ...reader import Reader
from ...sections import parse_pi, parse_plant

__all__ = ["VFDFilterSpec", "VFDSpec", "parse_spec", "parse_filter", "DESIRED_KINDS", "OBJECTIVES"]

#: Named desired magnitudes per band (a number is a constant magnitude).
DESIRED_KINDS = ("unity", "q", "zero")
#: Objectives of the F(z, d) design.
OBJECTIVES = ("wls", "minimax")


@dataclass(frozen=True)
class VFDFilterSpec:
    """The LP FIR-VFDF specification (seed 000 eq. 2-14, Sec. II-D).

    Attributes
    ----------
    length : int
        ``L = N2 - N1 + 1`` (6 in the seed).
    n1 : int
        ``N1`` (-1 in the seed); ``N2 = N1 + L - 1``.
    k : int
        ``K``, the degree of the coefficient polynomials in ``d`` (eq. 3; 10).
    s_omega, s_d : int
        Grid sizes: ``omega_i = i pi / S_omega``, ``d_j = j / S_d`` (eq. 6; 100, 100).
    band_edges : tuple of float
        Interior band edges in fractions of ``pi``, increasing (seed: 0.32, 0.99 for the
        pass-, transition- and stopband ``[0, 0.32)``, ``[0.32, 0.99)``, ``[0.99, 1]``).
    weights : tuple of float
        ``W(omega)`` per band (seed: ``100^2 : 1 : 50^2``).
    desired : tuple
        Desired magnitude ``A(omega)`` per band: ``"unity"`` (1), ``"zero"`` (0),
        ``"q"`` (``|q(e^{j omega})| = cos^2(omega/2)`` of ``q(z) = 0.25 z^-1 + 0.5 + 0.25 z``,
        the filter the seed's design approximates, Sec. II-D) or a constant.
    objective : {"wls", "minimax"}
        Weighted least squares (eq. 6) or the weighted Chebyshev error.
    max_gain : float or None
        ``|F(e^{j omega}, d)| <= max_gain`` on the verification grid (Theorem 1 assumes 1).
    small_gain_margin : float or None
        ``eps`` of ``|F| |1 - kc B_u B_f / beta^2| <= 1 - eps`` for all ``omega, d`` (eq. 21-22).
    """

    length: int
    n1: int
    k: int
    s_omega: int
    s_d: int
    band_edges: tuple
    weights: tuple
    desired: tuple
    objective: str = "wls"
    max_gain: float | None = None
    small_gain_margin: float | None = None

    @property
    def n2(self) -> int:
        return self.n1 + self.length - 1


@dataclass(frozen=True)
class VFDSpec:
    """Typed content of a ``vfd`` problem file.

    Attributes
    ----------
    plant : DiscreteTF
        Seed 000 eq. (26) at ``fs_hz``.
    kp, ki : float
        PI ``C_f(z) = kp + ki Ts/(z - 1)`` (Table I: 0.1, 6000).
    kc : float
        RC gain (Table I: 1; stability needs ``0 < kc < 2``, eq. 23).
    q_taps : ndarray
        Zero-phase low-pass ``q(z)`` of RC and LIFRC, taps for ``n = -(len-1)/2 ..``
        (Sec. II-D: 0.25, 0.5, 0.25).
    lagrange_order : int
        ``M`` of the Lagrange fractional delay of LIFRC (eq. 24-25; 3).
    filter : VFDFilterSpec
    evaluation : dict or None
        ``scan_hz``, ``range_um``, ``periods``, ``steady_periods``, ``simulate``.
    """

    plant: DiscreteTF
    kp: float
    ki: float
    kc: float
    q_taps: np.ndarray
    lagrange_order: int
    filter: VFDFilterSpec
    evaluation: dict | None

    @property
    def fs_hz(self) -> float:
        return self.plant.fs_hz


def parse_filter(r: Reader) -> VFDFilterSpec:
    """Read a ``[filter]`` table (see :class:`VFDFilterSpec`)."""
    length = r.int("length", min=1)
    n1 = r.int("n1")
    k = r.int("K", min=0)
    s_omega = r.int("s_omega", min=2)
    s_d = r.int("s_d", min=1)
    if k >= s_d:
        raise r.error("K", f"expected K < s_d = {s_d} (D^T D is singular otherwise, seed 000 "
                           f"Appendix B), got K = {k}")
    if 2 * length > 2 * (s_omega + 1):
        raise r.error("length", f"expected at most {s_omega + 1} taps for s_omega = {s_omega}, "
                                f"got {length}")
    edges = r.floats("band_edges", min_length=0, increasing=True)
    if np.any(edges <= 0) or np.any(edges >= 1):
        raise r.error("band_edges", f"expected fractions of pi strictly inside (0, 1), got "
                                    f"{edges.tolist()}")
    nb = edges.size + 1
    weights = r.floats("weights", length=nb, positive=True)
    raw = r.value("desired", ["unity"] + ["q"] * (nb - 2) + ["zero"] if nb > 1 else ["unity"],
                  kind="list[str or float]", choices=DESIRED_KINDS,
                  doc="or a number >= 0; one entry per band")
    if not isinstance(raw, list) or len(raw) != nb:
        raise r.error("desired", f"expected a list of {nb} entries (one per band), got {raw!r}")
    desired = []
    for i, v in enumerate(raw):
        if isinstance(v, str):
            if v not in DESIRED_KINDS:
                raise r.error("desired", f"item {i}: expected one of {DESIRED_KINDS} or a "
                                         f"number, got {v!r}")
            desired.append(v)
        elif isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) \
                and v >= 0:
            desired.append(float(v))
        else:
            raise r.error("desired", f"item {i}: expected a name or a non-negative number, "
                                     f"got {v!r}")
    objective = r.str("objective", "wls", choices=OBJECTIVES)
    max_gain = r.float("max_gain", None, positive=True)
    margin = r.float("small_gain_margin", None, min=0.0, below=1.0)
    r.finish()
    return VFDFilterSpec(length, n1, k, s_omega, s_d, tuple(edges.tolist()),
                      tuple(weights.tolist()), tuple(desired), objective, max_gain, margin)


def parse_spec(r: Reader) -> VFDSpec:
    """Read the ``vfd`` sections: ``[plant]``, ``[controller]``, ``[rc]``, ``[filter]``,
    ``[evaluation]`` (optional)."""
    plant = parse_plant(r.section("plant"))
    c = r.section("controller")
    kp, ki = parse_pi(c)
    c.finish()
    rc = r.section("rc")
    kc = rc.float("kc")
    q = rc.floats("lowpass", [0.25, 0.5, 0.25])
    if q.size % 2 == 0:
        raise rc.error("lowpass", f"expected an odd number of zero-phase taps, got {q.size}")
    m_lag = rc.int("lagrange_order", 3, min=1)
    rc.finish()
    filt = parse_filter(r.section("filter"))
    ev = r.optional_section("evaluation")
    evaluation = None
    if ev is not None:
        evaluation = {
            "scan_hz": ev.floats("scan_hz", positive=True).tolist(),
            "range_um": ev.float("range_um", positive=True),
            "periods": ev.int("periods", min=2),
            "steady_periods": ev.int("steady_periods", min=1),
            "simulate": ev.bool("simulate", True),
        }
        if evaluation["steady_periods"] >= evaluation["periods"]:
            raise ev.error("steady_periods", f"expected fewer than periods = "
                                             f"{evaluation['periods']}, got "
                                             f"{evaluation['steady_periods']}")
        nyq = plant.fs_hz / 2
        bad = [f for f in evaluation["scan_hz"] if f >= nyq]
        if bad:
            raise ev.error("scan_hz", f"expected frequencies below Nyquist {nyq:g} Hz, got {bad}")
        for f in evaluation["scan_hz"]:
            try:
                sample_period(plant.fs_hz, f)  # the exact steady state needs one
            except ValueError as exc:
                raise ev.error("scan_hz", f"{f!r} Hz has no sample period for the exact "
                                          f"steady state ({exc})") from None
        ev.finish()
    return VFDSpec(plant, kp, ki, kc, q, m_lag, filt, evaluation)
