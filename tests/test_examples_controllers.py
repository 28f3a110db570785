"""The shipped examples beyond the papers' PI (problems/rigid_body_fdfrc.toml,
problems/mrc_integral_notch.toml; docs/examples/), each against an independent computation:
python-control builds the same plant and controller (its own tustin with prewarp, its own
closed loop) for the baseline check, a long time simulation checks the almost periodic
steady state, and the notch's zero is where it was put.

Sources: L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
nanopositioning stages ... low-pass FIR variable fractional delay filter", IEEE/ASME T-Mech
(the FDFRC scheme and its filter); C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed
tracking of a nanopositioning stage using modified repetitive control", IEEE T-ASE 2015
(eq. 22, the stage; eq. 12, 18, 21, the q(z) design).
"""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from synth import load_problem, synthesize
from synth.problem import read_toml
from synth.tasks.vfd.evaluate import evaluate_scan

ROOT = Path(__file__).resolve().parents[1] / "problems"
FS = 50e3


def _max_pole(plant, controller) -> float:
    return float(np.max(np.abs(control.poles(control.feedback(plant * controller, 1)))))


@pytest.fixture(scope="module")
def rigid():
    return synthesize(ROOT / "rigid_body_fdfrc.toml", evaluate=False)


def test_rigid_body_baseline_against_python_control(rigid):
    """The double integrator wn^2/s^2 (ZOH, one sample of delay) under the PID + lead, its
    tustin prewarped at 600 Hz done by python-control: the baseline check's closed-loop pole
    modulus to 1e-9; the plant's two poles sit on the unit circle."""
    wn = 2 * np.pi * 200.0
    g = control.sample_system(control.tf([wn ** 2], [1, 0, 0]), 1 / FS, method="zoh")
    g = g * control.tf([1], [1, 0], 1 / FS)
    raw = read_toml(ROOT / "rigid_body_fdfrc.toml")["controller"]
    zeros = [complex(*z) for z in raw["zeros"]]
    c = control.zpk(zeros, raw["poles"], raw["gain"])
    cd = control.sample_system(c, 1 / FS, method="tustin", prewarp_frequency=2 * np.pi * 600)
    check = next(x for x in rigid.certificate.checks if x.name == "baseline_stability")
    assert check.value == pytest.approx(_max_pole(g, cd), abs=1e-9)
    assert np.allclose(np.abs(control.poles(g)), [1.0, 1.0, 0.0], atol=1e-12)
    assert rigid.status == "optimal" and rigid.certificate.passed


@pytest.mark.parametrize("scan_hz", [161.8034, 271.8281828])
def test_rigid_body_steady_state_at_a_non_integer_period(rigid, scan_hz):
    """At N = 309.017 and 183.94 samples the predicted (almost periodic) e_rms of every
    scheme agrees with a 4000-period simulation to 1e-3."""
    st = rigid.artifacts["setup"]
    row = evaluate_scan(st, np.asarray(rigid.values["G"]), scan_hz,
                        {"range_um": 2.5, "periods": 4400, "steady_periods": 4000})
    assert row["steady_state"]["kind"] == "almost periodic"
    for name, r in row["schemes"].items():
        assert r["e_rms_pct"] == pytest.approx(r["e_rms_pct_predicted"], rel=1e-3), name


def test_integral_notch_against_python_control():
    """Eq. (22)'s stage under Ki Ts/(z - 1) times the 13.4 kHz notch: the baseline check
    against python-control's closed loop to 1e-9; the controller's response vanishes at the
    notch (1e-9 of its size elsewhere, the coefficients' 10 digits); MRC's q(z) is the PI
    problem's (C.-X. Li et al. invert the plant, eq. 4-6, not the closed loop: the q design
    sees the controller only through the closed-loop checks), and it certifies."""
    d = synthesize(ROOT / "mrc_integral_notch.toml", evaluate=False)
    pi = synthesize(ROOT / "mrc_lowpass.toml", evaluate=False)
    raw = read_toml(ROOT / "mrc_integral_notch.toml")
    num = np.polymul([1.0, 0.5351, 2.561], [1.0, -4.552, 8.908]) * 0.0094
    den = np.polymul(np.polymul([1.0, -0.8756, 0.2821], [1.0, 0.208, 0.8655]), [1.0, 0.0])
    p = control.tf(num, den, 1 / FS)
    sos = raw["controller"]["blocks"][1]["sections"][0]
    c = control.tf([0.12], [1.0, -1.0], 1 / FS) * control.tf(sos[:3], sos[3:], 1 / FS)
    check = next(x for x in d.certificate.checks if x.name == "baseline_stability")
    assert check.value == pytest.approx(_max_pole(p, c), abs=1e-9)
    w0 = 2 * np.pi * 13403.8 / FS
    tf = load_problem(ROOT / "mrc_integral_notch.toml").spec.controller.tf
    # the notch's zero on the unit circle at w0, up to its 10-digit coefficients
    assert abs(tf.frequency_response([w0])[0]) < 1e-9 * abs(tf.frequency_response([0.5])[0])
    assert d.values["cutoff_hz"] == pytest.approx(pi.values["cutoff_hz"], rel=1e-9)
    assert d.status == "optimal" and d.certificate.passed
