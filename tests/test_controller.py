"""synth.problem.controller: any LTI baseline controller, from TOML and from Python.

Sources: the PI of L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
nanopositioning stages ... low-pass FIR variable fractional delay filter", IEEE/ASME T-Mech
(Table I: kp = 0.1, ki = 6000 at 50 kHz) written in every form; the discretisations against
scipy.signal (cont2discrete, bilinear_zpk) as independent computations.
"""

from __future__ import annotations

import copy
from pathlib import Path

import control
import numpy as np
import pytest
from click.testing import CliRunner
from scipy import signal

from synth import ProblemError, load_problem, synthesize
from synth.cli import main
from synth.lti import pi_controller
from synth.problem import read_toml
from synth.problem.controller import parse_controller
from synth.problem.reader import Reader

ROOT = Path(__file__).resolve().parents[1]
VFD = ROOT / "problems" / "fractional_rc.toml"
FS = 50e3
KP, KI = 0.1, 6000.0
W = np.linspace(1e-3, np.pi, 2001)          # rad/sample, the PI's pole at DC excluded
PI = pi_controller(KP, KI, FS)
B, A = [KP, KI / FS - KP], [1.0, -1.0]      # the PI in z^-1: (b0 + b1 z^-1)/(1 - z^-1)


def _parse(table, fs=FS):
    return parse_controller(Reader(table, "<dict>", "controller"), fs)


def _resp(c):
    return c.tf.frequency_response(W)


@pytest.mark.parametrize("table", [
    {"kind": "tf", "num": B, "den": A},
    {"kind": "zpk", "zeros": [1.0 - KI / (FS * KP)], "poles": [1.0], "gain": KP},
    {"kind": "sos", "sections": [[B[0], B[1], 0.0, 1.0, -1.0, 0.0]]},
    {"kind": "ss", "A": [[1.0]], "B": [[1.0]], "C": [[KI / FS]], "D": [[KP]]},
    {"kind": "discrete", "fs_hz": FS, "num": B, "den": A},
    {"kind": "blocks", "blocks": [{"kp": KP, "ki": KI}, {"kind": "tf", "num": [1.0],
                                                          "den": [1.0]}]},
], ids=["tf", "zpk", "sos", "ss", "discrete", "blocks"])
def test_every_form_of_the_papers_pi_is_the_pi(table):
    """Table I's PI written as tf, zpk, sos, ss, a plant-style table or a cascade is
    ``kp + ki Ts/(z - 1)`` on the unit circle to 1e-12 (relative)."""
    c = _parse(table)
    np.testing.assert_allclose(_resp(c), PI.frequency_response(W), rtol=1e-12)
    assert c.tf.factors is not None  # kept in factored form


def test_pi_table_is_the_papers_pi_exactly():
    """``kind = "pi"`` (the default) is :func:`synth.lti.pi_controller` itself: the shipped
    designs' numbers do not move."""
    c = _parse({"kp": KP, "ki": KI})
    assert c.kind == "pi" and (c.kp, c.ki) == (KP, KI)
    assert c.tf.num.tolist() == PI.num.tolist() and c.tf.den.tolist() == PI.den.tolist()


def test_cascade_is_the_product():
    """A PI then a notch (second-order section): the response is their product."""
    w0 = 2 * np.pi * 5000 / FS
    notch = [1.0, -2 * np.cos(w0), 1.0, 1.0, -1.8 * np.cos(w0), 0.81]
    c = _parse({"kind": "blocks", "blocks": [{"kp": KP, "ki": KI},
                                            {"kind": "sos", "sections": [notch]}]})
    b, a = signal.sos2tf(np.array([notch]))
    _, h = signal.freqz(b, a, worN=W)
    np.testing.assert_allclose(_resp(c), PI.frequency_response(W) * h, rtol=1e-10)


LEAD = {"zeros": [-2000.0], "poles": [0.0, -20000.0], "gain": 30.0}   # a PI with a lead


@pytest.mark.parametrize("method, prewarp", [("tustin", None), ("tustin", 1500.0),
                                             ("zoh", None)])
def test_continuous_controllers_match_scipy(method, prewarp):
    """``domain = "s"`` discretised by tustin (prewarped or not) and zoh against
    scipy.signal.bilinear_zpk / cont2discrete, to 1e-9 relative."""
    t = {"kind": "zpk", "domain": "s", "discretize": method, **LEAD}
    if prewarp is not None:
        t["prewarp_hz"] = prewarp
    c = _parse(t)
    z, p, k = np.array(LEAD["zeros"]), np.array(LEAD["poles"]), LEAD["gain"]
    if method == "tustin":
        fs = FS if prewarp is None else np.pi * prewarp / np.tan(np.pi * prewarp / FS)
        zd, pd, kd = signal.bilinear_zpk(z, p, k, fs)
        ref = signal.freqz_zpk(zd, pd, kd, worN=W)[1]
    else:
        num, den = signal.zpk2tf(z, p, k)
        bd, ad, _ = signal.cont2discrete((num, den), 1 / FS, method="zoh")
        ref = signal.freqz(np.ravel(bd), ad, worN=W)[1]
    np.testing.assert_allclose(_resp(c), ref, rtol=1e-9)
    if prewarp is not None:  # the prewarped frequency maps exactly
        wp = 2 * np.pi * prewarp
        hs = k * np.prod(1j * wp - z) / np.prod(1j * wp - p)
        hz = c.tf.frequency_response([wp / FS])[0]
        assert hz == pytest.approx(hs, rel=1e-12)


def test_matched_maps_poles_and_zeros_by_exp():
    """``matched``: poles and zeros at ``exp(s Ts)``, the excess zero at -1, the gain
    matched at fs/100 (a pole at s = 0 here)."""
    c = _parse({"kind": "zpk", "domain": "s", "discretize": "matched", **LEAD})
    z, p, _ = c.tf.zpk()
    np.testing.assert_allclose(np.sort(p.real), np.sort(np.exp(np.array(LEAD["poles"]) / FS)),
                               rtol=1e-15)
    np.testing.assert_allclose(np.sort(z.real), [-1.0, np.exp(-2000.0 / FS)], rtol=1e-15)
    w = 2 * np.pi * FS / 100
    hs = 30.0 * (1j * w + 2000) / ((1j * w) * (1j * w + 20000))
    assert abs(c.tf.frequency_response([w / FS])[0]) == pytest.approx(abs(hs), rel=1e-12)


def _vfd(controller):
    raw = copy.deepcopy(read_toml(VFD))
    raw["controller"] = controller
    raw.pop("evaluation")
    return synthesize(load_problem(raw))


def test_toml_and_python_forms_give_the_same_design():
    """The same controller as a TOML tf table, a python-control TransferFunction and a
    scipy dlti: the same vfd design (G) and certificate to 1e-12, and the PI's design to
    1e-9 (the factored closed loop against the PI's polynomials)."""
    toml = _vfd({"kind": "tf", "num": B, "den": A})
    ctl = _vfd(control.tf(B, A, 1 / FS))
    sci = _vfd(signal.dlti(B, A, dt=1 / FS))
    pi = _vfd({"kp": KP, "ki": KI})
    g = np.asarray(toml.values["G"])
    for other, tol in ((ctl, 1e-12), (sci, 1e-12), (pi, 1e-9)):
        np.testing.assert_allclose(np.asarray(other.values["G"]), g, rtol=tol, atol=tol)
        for a, b in zip(other.certificate.checks, toml.certificate.checks, strict=True):
            assert a.value == pytest.approx(b.value, rel=tol, abs=tol), a.name
    assert toml.certificate.passed


def test_a_notched_controller_designs():
    """Beyond the papers: Table I's PI with a notch at 5 kHz, from TOML, designs (optimal);
    the baseline check is the closed loop's pole modulus, below 1, named for the cascade;
    the small-gain checks are the notched loop's own (FDFRC's eq. 21 is 1.0026 here: this
    notch costs the paper design its certificate, which the certificate says)."""
    w0 = 2 * np.pi * 5000 / FS
    notch = [1.0, -2 * np.cos(w0), 1.0, 1.0, -1.8 * np.cos(w0), 0.81]
    d = _vfd({"kind": "blocks", "blocks": [{"kp": KP, "ki": KI},
                                          {"kind": "sos", "sections": [notch]}]})
    checks = {c.name: c for c in d.certificate.checks}
    assert d.status == "optimal" and checks["baseline_stability"].value < 1
    assert "controller cascade (PI, sos" in checks["baseline_stability"].description
    assert checks["small_gain_FDFRC"].value == pytest.approx(1.0026, abs=5e-4)


def test_unstable_loop_names_the_controller_and_the_pole(tmp_path):
    """A controller that does not stabilise the plant: one line, exit 2, naming the
    controller key, the controller and the unstable closed-loop pole."""
    raw = copy.deepcopy(read_toml(VFD))
    raw["controller"] = {"kind": "tf", "num": [3.0, 0.02], "den": [1.0, -1.0]}
    with pytest.raises(ProblemError, match=r"controller: the baseline loop with the tf .* "
                                           r"is unstable: .*\(pole at z = "):
        synthesize(load_problem(raw))
    f = tmp_path / "unstable.toml"
    text = VFD.read_text()
    start, end = text.index("[controller]"), text.index("[rc]")
    f.write_text(text[:start] + '[controller]\nkind = "tf"\nnum = [3.0, 0.02]\n'
                 'den = [1.0, -1.0]\n\n' + text[end:])
    r = CliRunner().invoke(main, ["design", str(f), "--no-evaluate"])
    assert r.exit_code == 2 and "pole at z =" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize("table, match", [
    ({"kind": "tf", "num": [1.0, 0.0, 0.0], "den": [1.0]}, None),
    ({"kind": "zpk", "zeros": [[0.5, 0.1]], "poles": [0.2, 0.3], "gain": 1.0},
     r"controller\.zeros: expected conjugate pairs"),
    ({"kind": "zpk", "zeros": [0.5, 0.4], "poles": [0.2], "gain": 1.0},
     r"controller: expected a proper controller"),
    ({"kind": "tf", "num": B, "den": A, "discretize": "zoh"},
     r"controller\.discretize: a discrete controller is not discretised again"),
    ({"kind": "pid"}, r"controller\.kind: expected one of"),
    ({"kind": "discrete", "fs_hz": 10e3, "num": B, "den": A},
     r"controller\.fs_hz: expected the plant's rate 50000 Hz"),
    ({"kind": "zpk", "domain": "s", "discretize": "zoh", "prewarp_hz": 100.0, **LEAD},
     r"controller\.prewarp_hz: only for discretize"),
    ({"kind": "blocks", "blocks": []}, r"controller\.blocks: expected at least one"),
])
def test_bad_controller_tables(table, match):
    """Every mistake names the key; a non-causal transfer function in z^-1 is impossible
    (its padding makes it proper), so that row is accepted."""
    if match is None:
        assert _parse(table).tf.relative_degree == 0
        return
    with pytest.raises(ProblemError, match=match):
        _parse(table)


@pytest.mark.parametrize("problem, options", [("mrc_lowpass.toml", {"fir": False}),
                                              ("compose_mrc_fractional.toml", {})])
def test_toml_and_python_forms_agree_in_every_task(problem, options):
    """mrc_lowpass and compose read the same [controller]: the tf table and the
    python-control object of Table I's PI give the same design values to 1e-12."""
    def run(controller):
        raw = copy.deepcopy(read_toml(ROOT / "problems" / problem))
        raw["controller"] = controller
        raw.pop("evaluation", None)
        return synthesize(load_problem(raw), evaluate=False, **options)

    a = run({"kind": "tf", "num": B, "den": A})
    b = run(control.tf(B, A, 1 / FS))
    assert a.status == b.status == "optimal"

    def flat(v):
        if isinstance(v, dict):  # timings aside
            return [x for k in sorted(v) if "seconds" not in k for x in flat(v[k])]
        if isinstance(v, list | tuple):
            return [x for e in v for x in flat(e)]
        return [float(v)] if isinstance(v, int | float) and not isinstance(v, bool) else []

    np.testing.assert_allclose(flat(b.to_dict()["design"]), flat(a.to_dict()["design"]),
                               rtol=1e-12, atol=1e-12)
    for x, y in zip(a.certificate.checks, b.certificate.checks, strict=True):
        assert y.value == pytest.approx(x.value, rel=1e-12, abs=1e-12), x.name
