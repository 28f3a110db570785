"""Problem-file sections of the ``mrc_lowpass`` task (C.-X. Li et al. (2015) [1]_) and their
typed form.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...plant import Plant, measurements_of
from ...problem.controller import Controller, open_loop_plant, parse_controller
from ...problem.reader import Reader
from ...problem.sections import parse_plant

__all__ = ["BOUNDS_FROM", "MRCSpec", "parse_spec"]

#: Values of ``[lowpass] bounds_from``.
BOUNDS_FROM = ("model", "measured", "both")


@dataclass(frozen=True)
class MRCSpec:
    """Typed content of a ``mrc_lowpass`` problem file.

    Attributes
    ----------
    plant : synth.plant.Plant
        C.-X. Li et al. (2015) [1]_ eq. (22): discrete (``fs_hz`` set); read through the
        plant interface.
    kp, ki : float or None
        PI gains, ``C(z) = kp + ki Ts/(z - 1)`` (Sec. III-C); None for another controller
        (``controller``: :func:`synth.problem.controller.parse_controller`).
    r0, r_inf, unity_hz : float
        MultiplicativeUncertainty weight (see :class:`~.bounds.MultiplicativeUncertainty`).
    i_max : int
        Largest exponent ``i`` of ``q = (a z^-1 + b + a z)^i`` tried (eq. 10, 21).
    cutoff_gain : float
        ``|q(omega_c)|`` defining the cutoff (0.707, eq. 21).
    rolloff_lambda, rolloff_hz : float
        ``|q(omega_h)| <= lambda`` (eq. 21).
    margin : float
        Relative tightening of every bound in the design (the certificate needs
        strict inequalities).
    grid_points : int
        Design grid on ``[0, pi]``.
    fir_half_length : int
        ``M`` of the general zero-phase FIR of length ``2M + 1``.
    fir_max_gain : float
        ``|q| <= fir_max_gain`` for the general FIR.
    fir_tol_hz : float
        Bisection tolerance on its cutoff.
    fir_dominate_family : bool
        Also require ``q_fir >= q_family`` below the family's cutoff (the family optimum
        meets it, so the FIR's cutoff is still >= the family's).
    beta : float
        Final MRC ``beta`` (Sec. III-C: 0.9).
    schedule_cycles : tuple(float, float)
        ``beta = 0`` until the first, linear to ``beta`` at the second (2.5, 4.5).
    evaluation : dict or None
        Simulation settings (see the problem file), ``None`` when absent.
    bounds_from : {"model", "measured", "both"}
        Where the LPs of eq. (21) evaluate the bounds ``L_s`` (12) and ``R`` (18)
        (``[lowpass] bounds_from``): the model's design grid, the measured frequencies of
        the plant's measurement, or both (a constraint per grid point and per measured
        point).  Default ``"model"`` when the plant has a model (a ``[plant.measured]``
        table then only adds the ``_measured`` checks), ``"measured"`` for a measured
        plant (``kind = "frd"`` / ``"records"``).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.
    """

    plant: Plant
    kp: float | None
    ki: float | None
    r0: float
    r_inf: float
    unity_hz: float
    i_max: int
    cutoff_gain: float
    rolloff_lambda: float
    rolloff_hz: float
    margin: float
    grid_points: int
    fir_half_length: int
    fir_max_gain: float
    fir_tol_hz: float
    fir_dominate_family: bool
    beta: float
    schedule_cycles: tuple
    evaluation: dict | None
    bounds_from: str = "model"
    controller: Controller | None = None

    @property
    def fs_hz(self) -> float:
        return self.plant.fs_hz


def _parse_evaluation(r: Reader, fs_hz: float) -> dict:
    ev = {}
    ev["scan_hz"] = tuple(float(v) for v in r.floats("scan_hz", positive=True))
    for f in ev["scan_hz"]:
        n = fs_hz / f
        if abs(n - round(n)) > 1e-9:
            raise r.error("scan_hz", f"expected scan frequencies with an integer period "
                                     f"fs_hz/scan_hz, got {f:g} Hz (N = {n:g})")
    ev["amplitude_um"] = r.float("amplitude_um", positive=True)
    ev["harmonics"] = r.int("harmonics", 7, min=1)
    ev["periods"] = r.int("periods", min=8)
    ev["steady_periods"] = r.int("steady_periods", min=1)
    if ev["steady_periods"] >= ev["periods"]:
        raise r.error("steady_periods", f"expected fewer than periods = {ev['periods']}, "
                                        f"got {ev['steady_periods']}")
    n = r.section("noise")
    ev["noise_rms_nm"] = n.float("rms_nm", nonneg=True)
    ev["noise_band_hz"] = n.float("band_hz", positive=True, below=fs_hz / 2)
    ev["seed"] = n.int("seed", 0, min=0)
    n.finish()
    h = r.section("hysteresis")
    ev["hyst_alpha_x"] = h.float("alpha_times_amplitude", positive=True)
    ev["hyst_b"] = h.float("b", positive=True, below=1.0)
    h.finish()
    im = r.section("impulse")
    ev["impulse_scan_hz"] = im.float("scan_hz", positive=True)
    nimp = fs_hz / ev["impulse_scan_hz"]
    if abs(nimp - round(nimp)) > 1e-9:
        raise im.error("scan_hz", f"expected an integer period fs_hz/scan_hz, got N = {nimp:g}")
    ev["impulse_input"] = im.float("input_amplitude", positive=True)
    ev["impulse_output_um"] = im.float("output_amplitude_um", positive=True)
    ev["impulse_samples"] = im.int("width_samples", 1, min=1)
    ev["impulse_at_period"] = im.int("at_period", min=6)
    ev["impulse_periods_after"] = im.int("periods_after", min=2)
    ev["recovery_factor"] = im.float("recovery_factor", 2.0, min=1.0)
    im.finish()
    r.finish()
    return ev


def parse_spec(r: Reader) -> MRCSpec:
    """Read the ``plant``, ``controller``, ``uncertainty``, ``lowpass``, ``fir``, ``mrc``
    and optional ``evaluation`` sections (see ``problems/mrc_lowpass.toml``).

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The problem table.
    """
    plant = parse_plant(r.section("plant"))
    if plant.fs_hz is None:
        raise r.error("plant.kind", "expected a discrete-time plant (seed 001 eq. 22), "
                                    "got a continuous one")
    controller = parse_controller(r.section("controller"), plant.fs_hz)
    kp, ki = controller.kp, controller.ki
    plant = open_loop_plant(plant, controller)  # a measured closed loop T -> P
    u = r.section("uncertainty")
    r0 = u.float("r0", nonneg=True, below=1.0)
    r_inf = u.float("r_inf", min=1.0)
    if not r_inf > 1.0:
        raise u.error("r_inf", f"expected a number > 1, got {r_inf:g}")
    unity_hz = u.float("unity_hz", positive=True, below=plant.fs_hz / 2)
    u.finish()
    lp = r.section("lowpass")
    i_max = lp.int("i_max", 12, min=1, max=64)
    cutoff_gain = lp.float("cutoff_gain", 0.707, positive=True, below=1.0)
    lam = lp.float("lambda", nonneg=True)
    rolloff_hz = lp.float("rolloff_hz", positive=True, max=plant.fs_hz / 2)
    margin = lp.float("margin", 1e-3, nonneg=True, below=0.5)
    grid = lp.int("grid_points", 2049, min=65)
    has_model = plant.model is not None
    bounds_from = lp.str("bounds_from", "model" if has_model else "measured",
                         choices=BOUNDS_FROM)
    if bounds_from != "measured" and not has_model:
        raise lp.error("bounds_from", f"expected \"measured\" for a plant given only by its "
                                      f"measurement (no model grid), got {bounds_from!r}")
    if bounds_from != "model" and not measurements_of(plant):
        raise lp.error("bounds_from", f"expected \"model\" for a plant without a measurement "
                                      f"(add a [plant.measured] table), got {bounds_from!r}")
    lp.finish()
    f = r.section("fir")
    m_half = f.int("half_length", 8, min=1, max=64)
    max_gain = f.float("max_gain", 1.0, min=cutoff_gain)
    tol_hz = f.float("tol_hz", 1.0, positive=True)
    dominate = f.bool("dominate_family", True)
    f.finish()
    mr = r.section("mrc")
    beta = mr.float("beta", nonneg=True, below=1.0)
    cyc = mr.floats("schedule_cycles", length=2, nonneg=True)
    if not cyc[0] <= cyc[1]:
        raise mr.error("schedule_cycles", f"expected [start, end] with start <= end, got "
                                          f"{cyc.tolist()}")
    mr.finish()
    ev_r = r.optional_section("evaluation")
    ev = None if ev_r is None else _parse_evaluation(ev_r, plant.fs_hz)
    return MRCSpec(plant=plant, kp=kp, ki=ki, r0=r0, r_inf=r_inf, unity_hz=unity_hz,
                   i_max=i_max, cutoff_gain=cutoff_gain, rolloff_lambda=lam,
                   rolloff_hz=rolloff_hz, margin=margin, grid_points=grid,
                   fir_half_length=m_half, fir_max_gain=max_gain, fir_tol_hz=tol_hz,
                   fir_dominate_family=dominate,
                   beta=beta, schedule_cycles=(float(cyc[0]), float(cyc[1])), evaluation=ev,
                   bounds_from=bounds_from, controller=controller)

