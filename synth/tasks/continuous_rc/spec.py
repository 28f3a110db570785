"""Problem-file sections of the ``continuous_rc`` task (Eielsen et al. [1]_) and their typed form.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...lti import ContinuousTF
from ...plant import measurements_of
from ...problem.reader import Reader
from ...problem.sections import parse_plant

__all__ = ["CRCSpec", "OpenLoopUncertainty", "parse_spec"]

LAWS = ("PI", "I")


@dataclass(frozen=True)
class OpenLoopUncertainty:
    """The over-bounding open-loop uncertainty weight ``w_G(s)`` of Eielsen et al. [1]_ eq. (4).

    The seed only plots ``w_G`` (Fig. 4); its text (Sec. 2.2) fixes the shape, and
    this is an over-bound built from it::

        w_G(s) = (dc_gain - floor) / (1 + s/w_l) + floor + (s/w_h)^2 / (1 + s/w_cap)^2

    * ``dc_gain = |w_G(0)|``: the low-frequency gain change of Fig. 3, "up to 80 %
      (~ -2 dB)" at 100 V.  Read as a relative deviation of 0.8 -- the
      conservative reading (the alternative, a gain ratio of 0.8, is a 0.2
      deviation, which this weight over-bounds);
    * ``low_corner_hz``: the gain uncertainty "diminishes when approaching the
      first resonance from below" (704 Hz), so it rolls off from here;
    * ``floor``: residual model error of eq. (3) up to ~2 kHz (Fig. 2);
    * ``high_corner_hz``: above it the unmodelled vibration modes (Fig. 2) make
      the relative error grow at 40 dB/decade, reaching 0 dB at ``high_corner_hz``;
    * ``high_cap_hz``: where that growth stops (keeps ``w_G`` proper).

    Examples
    --------
    >>> u = OpenLoopUncertainty(0.8, 150.0, 0.1, 2000.0, 50e3)
    >>> round(float(abs(u.response([0.0])[0])), 12)
    0.8
    >>> w = np.array([10.0, 3000.0])
    >>> bool(np.allclose(u.transfer_function().frequency_response(w), u.response(w)))
    True
    """

    dc_gain: float
    low_corner_hz: float
    floor: float
    high_corner_hz: float
    high_cap_hz: float

    def response(self, omega_rad_s) -> np.ndarray:
        """``w_G(j omega)`` on a grid (rad/s).

        Parameters
        ----------
        omega_rad_s : array_like
            Frequencies (rad/s).
        """
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        wl = 2 * np.pi * self.low_corner_hz
        wh = 2 * np.pi * self.high_corner_hz
        wc = 2 * np.pi * self.high_cap_hz
        low = (self.dc_gain - self.floor) / (1 + s / wl)
        return low + self.floor + (s / wh) ** 2 / (1 + s / wc) ** 2

    def transfer_function(self) -> ContinuousTF:
        """``w_G(s)`` as one rational function (the sum of the three terms)."""
        wl = 2 * np.pi * self.low_corner_hz
        wh = 2 * np.pi * self.high_corner_hz
        wc = 2 * np.pi * self.high_cap_hz
        lo = (np.array([self.dc_gain - self.floor]), np.array([1 / wl, 1.0]))
        fl = (np.array([self.floor]), np.array([1.0]))
        hi = (np.array([1 / wh**2, 0.0, 0.0]), np.polymul([1 / wc, 1.0], [1 / wc, 1.0]))
        num, den = np.array([0.0]), np.array([1.0])
        for n, d in (lo, fl, hi):
            num = np.polyadd(np.polymul(num, d), np.polymul(n, den))
            den = np.polymul(den, d)
        return ContinuousTF(num, den)


@dataclass(frozen=True)
class CRCSpec:
    """Typed content of a ``continuous_rc`` problem file (Eielsen et al. [1]_).

    Attributes
    ----------
    plant : ContinuousTF, ModelWithMeasurement, MeasuredResponse or MeasuredFamily
        ``G(s) = b0/(s^2 + a1 s + a0)`` (eq. 3, Table 1), with its measurement or family
        beside it (``[plant.measured]``), or only measured (``kind = "frd"``/``"records"``
        with ``file`` or, a family known only by its data, ``files``; continuous time:
        ``continuous = true`` is the default here).
    uncertainty : OpenLoopUncertainty
        ``w_G`` (eq. 4, Fig. 4).
    law : {"PI", "I"}
        Damping and tracking law (Sec. 3.2); ``filter_order`` 2 (eq. 17) or 1 (eq. 18).
    kp : float
        Fixed proportional gain of the PI (1 V/um, Sec. 4.1).
    ki_range, cutoff_range_hz : tuple
        Box of the exhaustive J_C grid (Fig. 9) and of the local refinement.
    tuning_grid : tuple(int, int)
        Points of that grid in ``k_i`` and ``omega_c``.
    l2_max_hz, l2_points : float, int
        Truncation of the L2 norm of eq. (20): ``J_C^2 = int_0^{w_max} (1-|T|)^2 d omega``
        on a uniform grid.
    q_order, q_cutoff_hz : int, float
        ``Q(s)``: unity-gain Butterworth of order ``n_r`` at ``omega_Q`` (Sec. 4.2.1).
    omega_T_range_hz, k_T_range : tuple
        Search box of ``(omega_T, k_T)`` (Fig. 11).
    k_T_grid, omega_T_grid : int
        Points of the exhaustive baseline grid (Fig. 11).
    band_hz : tuple
        Log-spaced design grid of eq. (22) ``[f_lo, f_hi]``.
    design_points : int
        Points of that grid (the certificate uses 8x more).
    rich_R : bool
        Also fit the richer ``R(s)`` (free numerator over the poles of ``Q``).
    q_cutoff_sweep_hz : tuple
        ``omega_Q`` values (Hz) of the Butterworth-vs-rich sweep (may be empty).
    delay_scan_hz, delay_h, delay_linear_range_um : tuple, float, float
        Reference of the delay offset (Sec. 4.2.2, Table 4; modified triangle Sec. 5.2).
    evaluation : dict or None
        Simulation set-up (Sec. 5, Table 5), ``None`` when absent.
    """

    plant: object
    uncertainty: OpenLoopUncertainty
    law: str
    kp: float
    filter_order: int
    ki_range: tuple
    cutoff_range_hz: tuple
    tuning_grid: tuple
    l2_max_hz: float
    l2_points: int
    q_order: int
    q_cutoff_hz: float
    omega_T_range_hz: tuple
    k_T_range: tuple
    k_T_grid: int
    omega_T_grid: int
    band_hz: tuple
    design_points: int
    rich_R: bool
    q_cutoff_sweep_hz: tuple
    delay_scan_hz: tuple
    delay_h: float
    delay_linear_range_um: float
    evaluation: dict | None


def _pair(r: Reader, name: str, *, positive: bool = True, nonneg: bool = False) -> tuple:
    v = r.floats(name, length=2)
    if positive and not np.all(v > 0):
        raise r.error(name, f"expected two positive numbers, got {v.tolist()}")
    if nonneg and not np.all(v >= 0):
        raise r.error(name, f"expected two non-negative numbers, got {v.tolist()}")
    if not v[0] < v[1]:
        raise r.error(name, f"expected [low, high] with low < high, got {v.tolist()}")
    return float(v[0]), float(v[1])


def _scan(r: Reader, name: str) -> tuple:
    v = r.floats(name)
    if not np.all(v > 0):
        raise r.error(name, f"expected positive frequencies, got {v.tolist()}")
    return tuple(float(x) for x in v)


def _parse_evaluation(r: Reader) -> dict:
    ev = {
        "implementation": r.str("implementation", choices=("digital", "analog")),
        "fs_hz": r.float("fs_hz", positive=True),
        "scan_hz": _scan(r, "scan_hz"),
        "linear_range_um": r.float("linear_range_um", positive=True),
        "h": r.float("h", 0.9, positive=True, max=1.0),
        "duration_s": r.float("duration_s", positive=True),
        "window_periods": r.int("window_periods", 2, min=1),
        "thiran_order": r.int("thiran_order", 2, min=1, max=8),
        "bbd_stages": r.int("bbd_stages", 1024, min=1),
        "extra": [],
    }
    for x in r.sections("extra", []):
        ev["extra"].append({"scan_hz": x.float("scan_hz", positive=True),
                            "linear_range_um": x.float("linear_range_um", positive=True),
                            "k_T": x.float("k_T", None, positive=True)})
        x.finish()
    r.finish()
    return ev


def parse_spec(r: Reader) -> CRCSpec:
    """Read the ``continuous_rc`` sections of a problem file.

    Sections: ``[plant]`` (continuous), ``[uncertainty]``, ``[control_law]``,
    ``[tuning]``, ``[rc]``, ``[delay]``, optional ``[evaluation]``.

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The problem table.

    Examples
    --------
    >>> from synth.problem import load_problem
    >>> from pathlib import Path
    >>> import synth
    >>> root = Path(synth.__file__).resolve().parents[1]
    >>> p = load_problem(root / "problems" / "continuous_rc.toml")
    >>> p.spec.law, p.spec.q_order
    ('PI', 6)
    """
    pr = r.section("plant")
    plant = parse_plant(pr, continuous=True)  # measured in continuous time by default
    if plant.fs_hz is not None:
        raise r.error("plant.kind", "expected a continuous-time plant (seed 003 eq. 3), got "
                                    "a discrete one")
    unc = _parse_uncertainty(r.section("uncertainty"))
    c = r.section("control_law")
    law = c.str("law", choices=LAWS)
    kp = c.float("kp", 1.0, nonneg=True) if law == "PI" else 0.0
    order = c.int("filter_order", min=1, max=2)
    c.finish()
    tuning = _parse_tuning(r.section("tuning"))
    rc = _parse_rc(r.section("rc"), plant, pr)
    d = r.section("delay")
    scan = _scan(d, "scan_hz")
    h = d.float("h", positive=True, max=1.0)
    lin = d.float("linear_range_um", positive=True)
    d.finish()
    ev_r = r.optional_section("evaluation")
    ev = _parse_evaluation(ev_r) if ev_r is not None else None
    return CRCSpec(plant=plant, uncertainty=unc, law=law, kp=kp, filter_order=order,
                   **tuning, **rc, delay_scan_hz=scan, delay_h=h, delay_linear_range_um=lin,
                   evaluation=ev)


def _parse_uncertainty(u: Reader) -> OpenLoopUncertainty:
    """``[uncertainty]``: the weight ``w_G`` of eq. (4), its floor below its DC gain and its
    cap above its high corner."""
    unc = OpenLoopUncertainty(
        dc_gain=u.float("dc_gain", nonneg=True),
        low_corner_hz=u.float("low_corner_hz", positive=True),
        floor=u.float("floor", nonneg=True),
        high_corner_hz=u.float("high_corner_hz", positive=True),
        high_cap_hz=u.float("high_cap_hz", positive=True),
    )
    if unc.floor > unc.dc_gain:
        raise u.error("floor", f"expected <= dc_gain = {unc.dc_gain:g}, got {unc.floor:g}")
    if unc.high_cap_hz <= unc.high_corner_hz:
        raise u.error("high_cap_hz", f"expected above high_corner_hz = {unc.high_corner_hz:g}, "
                                     f"got {unc.high_cap_hz:g}")
    u.finish()
    return unc


def _parse_tuning(t: Reader) -> dict:
    """``[tuning]``: the box and grid of the J_C search (Fig. 9), the L2 truncation of eq. 20."""
    ki_range = _pair(t, "ki_range")
    cut_range = _pair(t, "cutoff_range_hz")
    grid = t.floats("grid", length=2)
    if not np.all((grid >= 3) & (grid == np.round(grid))):
        raise t.error("grid", f"expected two integers >= 3, got {grid.tolist()}")
    l2_max = t.float("l2_max_hz", positive=True)
    l2_points = t.int("l2_points", min=100)
    t.finish()
    return {"ki_range": ki_range, "cutoff_range_hz": cut_range,
            "tuning_grid": (int(grid[0]), int(grid[1])), "l2_max_hz": l2_max,
            "l2_points": l2_points}


def _parse_rc(rc: Reader, plant, pr: Reader) -> dict:
    """``[rc]``: ``Q``, the ``(k_T, omega_T)`` search (Fig. 11), the design grid of eq. (22),
    the rich ``R`` and its ``omega_Q`` sweep; a plant known only by its data must have
    ``design_points`` measured points in ``band_hz`` (``pr``: its ``[plant]``)."""
    q_order = rc.int("q_order", min=1, max=12)
    q_cut = rc.float("q_cutoff_hz", positive=True)
    wt_range = _pair(rc, "omega_T_range_hz")
    kt_range = _pair(rc, "k_T_range", positive=False, nonneg=True)
    band = _pair(rc, "band_hz")
    sweep = tuple(float(x) for x in rc.floats("q_cutoff_sweep_hz", [], min_length=0))
    if any(x <= 0 for x in sweep):
        raise rc.error("q_cutoff_sweep_hz", f"expected positive frequencies, got {list(sweep)}")
    rich = rc.bool("rich_R", True)
    k_grid = rc.int("k_T_grid", min=3)
    w_grid = rc.int("omega_T_grid", min=3)
    points = rc.int("design_points", min=50)
    if plant.model is None:  # designed on the measured points of the band (eq. 22)
        _require_points(plant, pr, band, points)
    rc.finish()
    return {"q_order": q_order, "q_cutoff_hz": q_cut, "omega_T_range_hz": wt_range,
            "k_T_range": kt_range, "k_T_grid": k_grid, "omega_T_grid": w_grid,
            "band_hz": band, "design_points": points, "rich_R": rich,
            "q_cutoff_sweep_hz": sweep}


def _require_points(plant, pr: Reader, band: tuple, points: int) -> None:
    """Every measurement of a plant without a model has ``points`` frequencies in ``band``
    (any member could be the design grid's)."""
    members = measurements_of(plant)
    for k, m in enumerate(members):
        f = m.frequency_hz
        n = int(np.count_nonzero((f >= band[0]) & (f <= band[1])))
        if n < points:
            key = (f"files[{k}]" if len(members) > 1 or pr.has("files")
                   else "file" if pr.has("file") else None)
            raise pr.error(key, f"{m.source}: {n} measured frequencies in rc.band_hz = "
                                f"{list(band)} Hz, but the design grid needs "
                                f"rc.design_points = {points}: measure more points or "
                                "lower design_points")
