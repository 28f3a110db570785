"""Task ``toy_gain``: the largest learning gain of a plain RC loop under small gain (a toy).

The test suite's sixth task: it shows that a task needs nothing outside its own package
(docs/tasks/adding-a-task.md).  The loop is seed 000's RC without a learning filter,
``L = kc q z^-N / (1 - q z^-N)`` with reference injection, so the small gain of the
harness (:func:`synth.harness.small_gain`) is ``rho = |q| |1 - kc T|`` (seed 000
eq. 21 with ``F = q``, ``C_i = 1``).  The design is the largest ``kc`` with
``rho <= 1 - margin`` on the design grid (an SOCP; in closed form the intersection of
the per-frequency intervals of a quadratic in ``kc``); the certificate checks
``rho < 1`` on a grid 8x denser.
"""

import cvxpy as cp
import numpy as np

from synth.certify.continuum import continuum_check
from synth.certify.grid import verification_grid
from synth.harness import Stage, periodic_steady_state, sample_period, small_gain, triangle
from synth.lti import fir_response
from synth.problem.controller import parse_controller
from synth.problem.sections import parse_plant
from synth.result import Certificate
from synth.solve import solve
from synth.tasks.contract import Solution, Task, baseline_loop


def parse_spec(r):
    plant = parse_plant(r.section("plant"))
    controller = parse_controller(r.section("controller"), plant.fs_hz)  # any LTI one
    d = r.section("design")
    spec = {"plant": plant, "controller": controller, "q": d.floats("lowpass"),
            "grid_points": d.int("grid_points", min=2), "margin": d.float("margin", 0.05, min=0.0,
                                                                          below=1.0),
            "scan_hz": d.float("scan_hz", positive=True),
            "range_um": d.float("range_um", positive=True)}
    d.finish()
    return spec


def setup(spec):
    loop, check = baseline_loop(spec["plant"], spec["controller"].tf)
    return {"spec": spec, "loop": loop, "baseline": check}


def _rc_loop(st, kc):
    q, fs = st["spec"]["q"], st["loop"].fs_hz
    n = int(round(fs / st["spec"]["scan_hz"]))
    nq = (q.size - 1) // 2
    return st["loop"].with_rc([Stage.loop(q, delay=n - nq), Stage.filter(q, delay=n - nq,
                                                                         gain=kc)])


def design(st, *, method, solver, solver_options):
    sp = st["spec"]
    w = np.linspace(0.0, np.pi, sp["grid_points"])
    q = np.abs(fir_response(sp["q"], w, first_index=-(sp["q"].size // 2)))
    t, b = st["loop"].baseline_complementary(w), 1.0 - sp["margin"]
    if method == "cvxpy":
        kc = cp.Variable()
        prob = cp.Problem(cp.Maximize(kc), [cp.multiply(q, cp.abs(1 - kc * t)) <= b])
        res = solve(prob, solver=solver, solver_options=solver_options, context="toy kc")
        return Solution({"kc": res.objective}, res.status, res.objective)
    # |t|^2 k^2 - 2 Re(t) k + 1 - (b/q)^2 <= 0: an interval [lo, hi] of k at each frequency
    with np.errstate(divide="ignore"):
        c = 1.0 - (b / q) ** 2
    disc = t.real ** 2 - np.abs(t) ** 2 * c
    lo = (t.real - np.sqrt(np.maximum(disc, 0))) / np.abs(t) ** 2
    hi = (t.real + np.sqrt(np.maximum(disc, 0))) / np.abs(t) ** 2
    if np.any(disc < 0) or lo.max() > hi.min():
        return Solution({"kc": None}, "infeasible", None, "no kc meets the margin")
    return Solution({"kc": float(hi.min())}, "optimal", float(hi.min()))


def certificate(st, values):
    if values.get("kc") is None:
        return Certificate((st["baseline"],))
    w = verification_grid(st["spec"]["grid_points"])
    loop, kc = _rc_loop(st, values["kc"]), values["kc"]
    # rho = |q| |1 - kc T| with T = PC / (1 + PC): both factors rational in z, so the check
    # is proven between the grid points (synth.certify.continuum.continuum_check)
    p = st["spec"]["plant"]
    c = st["spec"]["controller"].tf
    pc_n, pc_d = np.polymul(p.num, c.num), np.polymul(p.den, c.den)
    one_minus_kt = (np.polyadd(pc_d, (1 - kc) * pc_n), np.polyadd(pc_d, pc_n))
    return Certificate((st["baseline"], continuum_check(
        "small_gain", lambda om: small_gain(loop, om), bound=1.0, omega=w,
        fs_hz=st["loop"].fs_hz, factors=[(st["spec"]["q"], [1.0]), one_minus_kt],
        description="|q| |1 - kc T| < 1 (seed 000 eq. 21 with F = q, C_i = 1), over the "
                    "whole band")))


def evaluate(st, values):
    sp, fs = st["spec"], st["loop"].fs_hz
    p, q = sample_period(fs, sp["scan_hz"])
    r = triangle(sp["range_um"], sp["scan_hz"], fs, q)
    rc = periodic_steady_state(_rc_loop(st, values["kc"]).sensitivity, r, fs_hz=fs,
                               scan_hz=sp["scan_hz"])
    pi = periodic_steady_state(st["loop"].sensitivity, r, fs_hz=fs, scan_hz=sp["scan_hz"])
    return {"e_rms_pct": rc.e_rms_pct, "pi_e_rms_pct": pi.e_rms_pct}, {}


def plot(design):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    w = np.linspace(1e-3, np.pi, 512)
    ax.semilogx(w, 20 * np.log10(np.abs(_rc_loop(design.artifacts["setup"],
                                                 design.values["kc"]).sensitivity(w))))
    ax.set(xlabel="omega (rad/sample)", ylabel="|S| (dB)", title="toy_gain")
    return fig


def export_tables(st, values):
    return {"q_taps": np.asarray(st["spec"]["q"], float)}, {"kc": values["kc"]}


class ToyGain(Task):
    """The toy task: the largest learning gain ``kc`` of plain RC under small gain."""

    NAME = "toy_gain"
    METHODS = ("cvxpy", "closed_form")

    def parse_spec(self, reader):
        return parse_spec(reader)

    def setup(self, spec):
        return setup(spec)

    def design(self, setup, *, method, solver, solver_options):
        return design(setup, method=method, solver=solver, solver_options=solver_options)

    def certificate(self, setup, values):
        return certificate(setup, values)

    def evaluate(self, setup, values):
        return evaluate(setup, values)

    def plot(self, design, **kwargs):
        return plot(design)

    def export_tables(self, setup, values):
        return export_tables(setup, values)
