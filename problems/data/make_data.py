"""Regenerate the measured-style data sets of problems/data/ from the seeds' models.

Run from anywhere: ``python problems/data/make_data.py --write`` writes the files;
``--check`` compares instead and exits 1 on a difference; without either, or with
``--help``, nothing is written.  The output is deterministic (fixed seeds, fixed number
formatting): on one machine the script regenerates the same bytes every time.  On another
machine the rounding of libm, of OpenBLAS's kernels and of the eigenvalue solve in
``np.roots`` may move the last printed digit (``seed000_measured.csv`` differs in the 11th
significant digit), so ``--check`` compares the parsed values, to :data:`RTOL` of each
column's (each array's) largest magnitude plus one unit in the last printed digit; the text
around them (comments, column names, keys, shapes, dtypes) must be equal.

For each seed plant (the ``[plant]`` table of its problem file) two CSV files in the
``kind = "frd"`` format (:mod:`synth.measured.readers`):

``<seed>_model.csv``
    ``f_hz,re,im``: the model's response, noise-free, on a dense grid.
``<seed>_measured.csv``
    ``f_hz,re,im,std``: what a measurement has and the model lacks --

    * an unmodelled, lightly damped (zeta = 0.01) mode above the model's band, added to
      the model; its peak is 10 dB above the model's magnitude at that frequency;
    * a fractional-sample delay (0.35 samples; 3.5 us for the continuous stage, 0.35
      samples of its 100 kHz controller);
    * H1-estimate noise: a sensor noise floor ``n(f) = 0.003 |G(0)| sqrt(1 + (f/5 kHz)^2)``
      (falling excitation at high frequency), ``N = 20`` averages, so the coherence
      ``gamma^2 = |G|^2 / (|G|^2 + n^2)`` is below one and each component of the estimate
      has the standard deviation ``std = n / sqrt(2 N)`` (Bendat and Piersol's random error,
      which for this noise model does not depend on ``|G|``); the file's ``std`` column is
      that value, the noise added is complex Gaussian with it (so about 39 % of the points
      lie within one std of the truth, 98.9 % within three: ``sigmas = 3``).

Also the small files of the test example ``tests/data/measured_plants.toml`` (one per
format the CSV files above do not show): ``tests/data/measured/stage_mimo.npz`` (a 2x2
response with ``std``), ``stage_tfestimate.mat`` (``f``, ``txy`` as MATLAB's
``tfestimate`` names them, v5 format with a fixed header), ``records.npz`` and
``records.csv`` (SISO input/output records of seed 000's plant with output noise).

Also ``seed004_measured.npz``, seed 004's 3x3 stand-in as a MIMO measurement
(:func:`build_seed004`), and ``seed004_family_<k>.npz``, ``k = 1..5``, a family of it at the
operating points of :data:`FAMILY` (:func:`build_seed004_family`).

Also three *families* (:func:`build_families`): ``<seed>_family_<k>.csv``, ``k = 1..5``,
five measurements of seed 000's, seed 001's and seed 003's stage at different operating
points (loads, temperatures): the model with its gain scaled by ``1 +- 10 %`` and its first
(lightly damped) resonance moved by ``+- 3 %`` (:data:`FAMILY`), H1 noise as above with its
``std``, no unmodelled mode and no delay; 501 points 0..fs/2 (50 Hz apart) for the discrete
stages, 501 log points 1 Hz - 50 kHz for seed 003 (its own random generator, so the
discrete families do not change).

Seeds: 000 (problems/fractional_rc.toml, discrete, 50 kHz, mode at 19 kHz), 001
(problems/mrc_lowpass.toml, discrete, 50 kHz, mode at 20 kHz), 003
(problems/continuous_rc.toml, continuous, mode at 5.2 kHz); and ``seed003_mode2k_measured.csv``,
seed 003 with the mode at 2 kHz instead (inside the RC's band: the data on which the model's
design fails its certificate, problems/continuous_rc_measured.toml).  Discrete grids: 2001 points,
0 to fs/2 (12.5 Hz apart); continuous: 1500 log-spaced points, 1 Hz to 50 kHz.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))

from synth.lti import ContinuousTF  # noqa: E402
from synth.problem import read_toml  # noqa: E402
from synth.problem.reader import Reader  # noqa: E402
from synth.problem.sections import parse_plant  # noqa: E402

SEED = 20240601
#: Relative tolerance of ``--check``, of each column's (array's) largest magnitude.  The
#: differences rounding makes across machines are below 5e-13 of it (the largest, seed 004's
#: modal sums and the family members' ``np.roots``: 4.5e-13 between the shipped files and
#: this script on a machine other than theirs), and the smallest deliberate change to a data
#: set (the noise, a seed, a mode, a format) moves values by 1e-5 of it or more: 1e-9 keeps
#: three decades on either side.
RTOL = 1e-9
AVERAGES = 20
DELAY_SAMPLES = 0.35
ZETA = 0.01
PEAK_DB = 10.0

# name, problem file, unmodelled mode (Hz), delay reference rate (Hz, for the continuous stage)
SETS = [
    ("seed000", "fractional_rc.toml", 19000.0, None),
    ("seed001", "mrc_lowpass.toml", 20000.0, None),
    ("seed003", "continuous_rc.toml", 5200.0, 100e3),
]

# measured-only variants (a <name>_measured.csv, no _model file), drawn after SETS
VARIANTS = [
    # seed 003 with the unmodelled mode at 2 kHz, inside the RC's band (omega_Q = 2 pi 2 kHz)
    ("seed003_mode2k", "continuous_rc.toml", 2000.0, 100e3),
]


# member k: (gain factor, resonance frequency factor); member 1 is the model itself
FAMILY = [(1.0, 1.0), (1.1, 0.97), (1.1, 1.03), (0.9, 0.97), (0.9, 1.03)]
FAMILY_SETS = [("seed000", "fractional_rc.toml"), ("seed001", "mrc_lowpass.toml")]
# continuous stages: 501 log points 1 Hz - 50 kHz (as many as the discrete families), the
# resonant pole pair scaled (frequency x shift, damping ratio kept)
CONTINUOUS_FAMILY_SETS = [("seed003", "continuous_rc.toml")]


def _plant(problem: str):
    raw = read_toml(ROOT / "problems" / problem)
    return parse_plant(Reader(raw["plant"], problem, "plant"))


def _grid(plant) -> np.ndarray:
    if plant.fs_hz is None:
        return np.logspace(0.0, np.log10(50e3), 1500)
    return np.linspace(0.0, plant.fs_hz / 2, 2001)


def _response(plant, f_hz):
    if plant.fs_hz is None:
        return plant.frequency_response(2 * np.pi * f_hz)
    return plant.frequency_response(2 * np.pi * f_hz / plant.fs_hz)


def _mode(plant, f_hz, mode_hz):
    """The unmodelled mode ``k w^2 / (s^2 + 2 zeta w s + w^2)`` (ZOH-sampled when discrete)."""
    w = 2 * np.pi * mode_hz
    peak = 10 ** (PEAK_DB / 20) * abs(complex(_response(plant, np.array([mode_hz]))[0]))
    mode = ContinuousTF([peak * 2 * ZETA * w**2], [1.0, 2 * ZETA * w, w**2])
    if plant.fs_hz is not None:
        mode = mode.discretize(plant.fs_hz)
    return _response(mode, f_hz)


def _delay(plant, f_hz, ref_hz):
    tau = DELAY_SAMPLES / (plant.fs_hz or ref_hz)
    return np.exp(-2j * np.pi * f_hz * tau)


def _csv(header_lines, columns, names, fmts) -> str:
    out = [f"# {line}" for line in header_lines]
    out.append(",".join(names))
    for row in zip(*columns, strict=True):
        out.append(",".join(fmt % v for fmt, v in zip(fmts, row, strict=True)))
    return "\n".join(out) + "\n"


def build() -> dict[str, str]:
    """File name -> content of every data set."""
    rng = np.random.default_rng(SEED)
    files = {}
    for name, problem, mode_hz, ref_hz in SETS + VARIANTS:
        plant = _plant(problem)
        f = _grid(plant)
        g = _response(plant, f)
        rate = "continuous time" if plant.fs_hz is None else f"fs_hz = {plant.fs_hz:g}"
        head = [f"{name}: the [plant] of problems/{problem} ({rate})",
                "generated by problems/data/make_data.py -- do not edit"]
        if (name, problem, mode_hz, ref_hz) in SETS:
            files[f"{name}_model.csv"] = _csv(
                head + ["noise-free frequency response of the model"],
                (f, g.real, g.imag), ("f_hz", "re", "im"), ("%.10g", "%.10e", "%.10e"))
        g0 = abs(complex(_response(plant, np.array([0.0]))[0]))
        noise = 0.003 * g0 * np.sqrt(1 + (f / 5e3) ** 2)
        std = noise / np.sqrt(2 * AVERAGES)
        true = (g + _mode(plant, f, mode_hz)) * _delay(plant, f, ref_hz)
        meas = true + std * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
        delay = (f"{DELAY_SAMPLES} samples" if plant.fs_hz is not None
                 else f"{DELAY_SAMPLES / ref_hz * 1e6:g} us")
        files[f"{name}_measured.csv"] = _csv(
            head + [f"measured-style: + unmodelled mode at {mode_hz:g} Hz (zeta = {ZETA}, "
                    f"+{PEAK_DB:g} dB), delay {delay}, H1 noise of {AVERAGES} averages",
                    "std: standard deviation of each component (radius = sigmas * std)"],
            (f, meas.real, meas.imag, std), ("f_hz", "re", "im", "std"),
            ("%.10g", "%.10e", "%.10e", "%.4e"))
    return files


def build_closed_loop() -> dict[str, str]:
    """The closed loop T of problems/rigid_body_fdfrc.toml (its plant under its controller),
    measured as a lab measures a running loop: noise of 0.1 % of |T| plus 1e-4 in each
    component (its own generator, seed ``SEED + 5``: the other files do not change)."""
    from synth.lti import feedback
    from synth.problem.controller import parse_controller

    rng = np.random.default_rng(SEED + 5)
    raw = read_toml(ROOT / "problems" / "rigid_body_fdfrc.toml")
    plant = parse_plant(Reader(raw["plant"], "rigid_body_fdfrc.toml", "plant"))
    c = parse_controller(Reader(raw["controller"], "rigid_body_fdfrc.toml", "controller"),
                         plant.fs_hz)
    f = _grid(plant)
    t = _response(feedback(plant, c.tf), f)
    std = (1e-3 * np.abs(t) + 1e-4) / np.sqrt(2)
    meas = t + std * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    head = ["rigid_body_closed_loop: the closed loop T = PC/(1 + PC) of problems/"
            "rigid_body_fdfrc.toml (fs_hz = 50000)",
            "generated by problems/data/make_data.py -- do not edit",
            "measured-style: noise of 0.1 % of |T| + 1e-4 per component",
            "std: standard deviation of each component (radius = sigmas * std)"]
    return {"rigid_body_closed_loop.csv": _csv(head, (f, meas.real, meas.imag, std),
                                               ("f_hz", "re", "im", "std"),
                                               ("%.10g", "%.10e", "%.10e", "%.4e"))}


def _mat_bytes(arrays: dict) -> bytes:
    """A MATLAB v5 file with a fixed header text (savemat writes the creation time)."""
    import io

    from scipy import io as sio

    buf = io.BytesIO()
    sio.savemat(buf, arrays, format="5", oned_as="column")
    data = buf.getvalue()
    text = b"MATLAB 5.0 MAT-file, written by problems/data/make_data.py"
    return text.ljust(116, b" ") + data[116:]


def _npz_bytes(arrays: dict) -> bytes:
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)   # zip members carry the fixed 1980 date: deterministic
    return buf.getvalue()


def _family_member(plant, gain: float, shift: float):
    """``(num, den)`` of the plant with its least damped pole pair's frequency times ``shift``
    (modulus kept) and its DC gain times ``gain``."""
    poles = np.roots(plant.den)
    if plant.fs_hz is None:   # continuous: the least damped pair (largest |p|/|Re p|) x shift
        k = int(np.argmax(np.where(poles.imag > 1e-9, np.abs(poles) / np.abs(poles.real),
                                   -1.0)))
        moved, one = poles[k] * shift, 0.0
    else:
        k = int(np.argmax(np.where(poles.imag > 1e-9, np.abs(poles), -1.0)))
        moved, one = np.abs(poles[k]) * np.exp(1j * np.angle(poles[k]) * shift), 1.0
    p = poles[k]
    others = np.delete(poles, [k, int(np.argmin(np.abs(poles - np.conj(p))))])
    den = np.real(np.poly(np.concatenate([others, [moved, np.conj(moved)]])))
    dc = np.polyval(plant.num, one) / np.polyval(plant.den, one)
    num = plant.num * gain * dc / (np.polyval(plant.num, one) / np.polyval(den, one))
    return num, den


def _family_members(files, rng, name, problem, plant, f, x, what):
    """The five members of ``plant`` (``FAMILY``) on ``f`` at ``x`` (``z`` or ``s``), noisy."""
    g0 = abs(plant.dcgain())
    std = 0.003 * g0 * np.sqrt(1 + (f / 5e3) ** 2) / np.sqrt(2 * AVERAGES)
    for k, (gain, shift) in enumerate(FAMILY, start=1):
        num, den = _family_member(plant, gain, shift)
        g = np.polyval(num, x) / np.polyval(den, x)
        meas = g + std * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
        head = [f"{name} family member {k}: the [plant] of problems/{problem} with gain "
                f"x {gain:g} and its {what.format(shift=shift)}",
                "generated by problems/data/make_data.py -- do not edit",
                f"H1 noise of {AVERAGES} averages; std: standard deviation of each "
                "component (radius = sigmas * std)"]
        files[f"{name}_family_{k}.csv"] = _csv(
            head, (f, meas.real, meas.imag, std), ("f_hz", "re", "im", "std"),
            ("%.10g", "%.10e", "%.10e", "%.4e"))


def build_families() -> dict[str, str]:
    """File name -> content of the family members (module docstring)."""
    rng = np.random.default_rng(SEED + 13)
    files = {}
    for name, problem in FAMILY_SETS:
        plant = _plant(problem)
        f = np.linspace(0.0, plant.fs_hz / 2, 501)
        _family_members(files, rng, name, problem, plant, f, np.exp(2j * np.pi * f / plant.fs_hz),
                        f"first resonance x {{shift:g}} (fs_hz = {plant.fs_hz:g})")
    # the continuous stage (seed 003): its own generator, so the files above do not change
    rng = np.random.default_rng(SEED + 14)
    for name, problem in CONTINUOUS_FAMILY_SETS:
        plant = _plant(problem)
        f = np.logspace(0.0, np.log10(50e3), 501)
        _family_members(files, rng, name, problem, plant, f, 2j * np.pi * f,
                        "resonance x {shift:g} (continuous time)")
    return files


def build_test_files() -> dict[str, bytes]:
    """File name (under tests/data/measured) -> content."""
    from scipy import signal

    rng = np.random.default_rng(SEED + 1)
    files = {}
    f = np.linspace(0.0, 25e3, 41)
    w = 2 * np.pi * f / 50e3
    g = _plant("fractional_rc.toml").frequency_response(w)
    H = np.stack([np.stack([g, 0.1 * g], -1), np.stack([0.05 * g, 0.8 * g], -1)], 1)
    files["stage_mimo.npz"] = _npz_bytes({"f_hz": f, "H": H, "std": 1e-3 + 0 * f})
    files["stage_tfestimate.mat"] = _mat_bytes({"f": f[1:], "txy": g[1:]})
    plant = _plant("fractional_rc.toml")
    b, a, d = plant.filter_coefficients()
    u = rng.standard_normal(4096)
    y = signal.lfilter(np.concatenate([np.zeros(d), b]), a, u)
    y = y + 0.01 * np.std(y) * rng.standard_normal(u.size)
    files["records.npz"] = _npz_bytes({"u": u[None, :, None], "y": y[None, :, None]})
    files["records.csv"] = ("u,y\n" + "".join(f"{x:.8e},{v:.8e}\n" for x, v in
                                              zip(u[:1024], y[:1024], strict=True))).encode()
    return files


MODE004_HZ = 3000.0


def build_seed004() -> dict[str, bytes]:
    """File name (under problems/data) -> content: seed 004's 3x3 stand-in as measured.

    ``seed004_measured.npz`` (``kind = "frd"``, MIMO): ``f_hz`` (1001 points, 0 to 10 kHz,
    10 Hz apart), ``H`` (1001, 3, 3) = the stand-in of problems/mimo_fir_inverse.toml plus
    an unmodelled mode the stand-in lacks (3 kHz: above the 1.5 kHz band of the checks,
    between the stand-in's modes; zeta = 0.01, shapes ``phi``, ``psi`` below, coupled into
    every pair: 11 to 28 dB above the stand-in's diagonal at 3 kHz)
    plus H1-style noise (each component of each element: standard deviation ``s(f) =
    0.003 sqrt(1 + (f/5 kHz)^2) / sqrt(2 * 20)``), and ``std`` = ``3 s(f)``, the root sum of
    squares of the nine elements' ``s`` (a bound on the spectral norm of the error at one
    standard deviation, the convention of MIMO records).  Its own generator (seed
    ``SEED + 4``): the files of :func:`build` and :func:`build_test_files` do not change.
    """
    import io

    from synth.tasks.fir_inverse.plant_section import parse_plant_table

    rng = np.random.default_rng(SEED + 4)
    raw = read_toml(ROOT / "problems" / "mimo_fir_inverse.toml")
    plant = parse_plant_table(Reader(raw["plant"], "mimo_fir_inverse.toml", "plant"))[0]
    fs = plant.fs_hz
    f = np.linspace(0.0, fs / 2, 1001)
    w = 2 * np.pi * f / fs
    G = plant.frequency_response(w)
    phi, psi = np.array([0.8, -0.5, 0.6]), np.array([0.5, 0.4, -0.45])
    wm = 2 * np.pi * MODE004_HZ
    mode = ContinuousTF([wm**2], [1.0, 2 * ZETA * wm, wm**2]).discretize(fs)
    g_mode = mode.frequency_response(w) * np.exp(-1j * w * plant.delay)
    H = G + 0.2 * g_mode[:, None, None] * np.outer(phi, psi)[None]
    s = 0.003 * np.sqrt(1 + (f / 5e3) ** 2) / np.sqrt(2 * AVERAGES)
    H = H + s[:, None, None] * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    buf = io.BytesIO()
    np.savez(buf, f_hz=f, H=H, std=3.0 * s)
    return {"seed004_measured.npz": buf.getvalue()}


def build_seed004_family() -> dict[str, bytes]:
    """File name -> content: ``seed004_family_<k>.npz``, ``k = 1..5``, five measurements of
    seed 004's stand-in at the operating points of :data:`FAMILY` (every input shape's gain
    times ``gain``, the first mode's frequency times ``shift``), H1-style noise and ``std``
    as :func:`build_seed004`, no unmodelled mode; 501 points 0..fs/2 (20 Hz apart).  Its own
    generator (seed ``SEED + 5``)."""
    import io

    from synth.tasks.fir_inverse.mimo_stage import ModalPlant
    from synth.tasks.fir_inverse.plant_section import parse_plant_table

    rng = np.random.default_rng(SEED + 5)
    raw = read_toml(ROOT / "problems" / "mimo_fir_inverse.toml")
    plant = parse_plant_table(Reader(raw["plant"], "mimo_fir_inverse.toml", "plant"))[0]
    f = np.linspace(0.0, plant.fs_hz / 2, 501)
    w = 2 * np.pi * f / plant.fs_hz
    s = 0.003 * np.sqrt(1 + (f / 5e3) ** 2) / np.sqrt(2 * AVERAGES)
    files = {}
    for k, (gain, shift) in enumerate(FAMILY, start=1):
        mode_hz = np.array(plant.mode_hz, dtype=float)
        mode_hz[0] *= shift
        member = ModalPlant(plant.fs_hz, mode_hz, plant.damping, plant.output_shapes,
                            gain * plant.input_shapes, amplifier_hz=plant.amplifier_hz,
                            delay=plant.delay)
        H = member.frequency_response(w)
        H = H + s[:, None, None] * (rng.standard_normal(H.shape)
                                    + 1j * rng.standard_normal(H.shape))
        buf = io.BytesIO()
        np.savez(buf, f_hz=f, H=H, std=3.0 * s)
        files[f"seed004_family_{k}.npz"] = buf.getvalue()
    return files


def _last_digit(text: str) -> float:
    """One unit in the last digit of ``text`` when it is in exponent form (``%.10e``: its
    digits are fixed), else 0 (``%g`` drops trailing zeros: the tolerance's relative part
    covers those columns)."""
    mantissa, e, exponent = text.lower().partition("e")
    if not e:
        return 0.0
    digits = sum(ch.isdigit() for ch in mantissa)
    return 10.0 ** (int(exponent) - digits + 1)


def _csv_difference(new: str, old: str, rtol: float) -> str | None:
    """Where the CSV text ``new`` differs from ``old`` beyond ``rtol`` (None: it does not)."""
    a, b = new.splitlines(), old.splitlines()
    if len(a) != len(b):
        return f"{len(a)} lines, the file has {len(b)}"
    rows, names = [], None
    for k, (x, y) in enumerate(zip(a, b, strict=True), start=1):
        if x.startswith("#") or y.startswith("#") or names is None:
            if x != y:                 # comments and the column names: the same text
                return f"line {k}: {x!r}, the file has {y!r}"
            if not x.startswith("#"):
                names = x.split(",")
            continue
        fx, fy = x.split(","), y.split(",")
        if len(fx) != len(fy):
            return f"line {k}: {len(fx)} fields, the file has {len(fy)}"
        rows.append((k, fx, fy))
    if not rows:
        return None
    new_v = np.array([[float(v) for v in fx] for _, fx, _ in rows])
    old_v = np.array([[float(v) for v in fy] for _, _, fy in rows])
    unit = np.array([[max(_last_digit(u), _last_digit(v)) for u, v in zip(fx, fy, strict=True)]
                     for _, fx, fy in rows])
    tol = rtol * np.abs(old_v).max(axis=0) + unit
    bad = np.abs(new_v - old_v) > tol
    if not bad.any():
        return None
    i, j = np.argwhere(bad)[0]
    return (f"line {rows[i][0]}, column {names[j]}: {rows[i][1][j]}, the file has "
            f"{rows[i][2][j]} (tolerance {tol[i, j]:.3g}; {int(bad.sum())} values differ)")


def _arrays(name: str, data: bytes) -> dict:
    import io

    if name.endswith(".npz"):
        with np.load(io.BytesIO(data)) as z:
            return {k: z[k] for k in z.files}
    from scipy import io as sio

    return sio.loadmat(io.BytesIO(data))


def _binary_difference(name: str, new: bytes, old: bytes, rtol: float) -> str | None:
    """Where the arrays of the ``.npz``/``.mat`` ``new`` differ from ``old`` beyond ``rtol``."""
    a, b = _arrays(name, new), _arrays(name, old)
    if sorted(a) != sorted(b):
        return f"arrays {sorted(a)}, the file has {sorted(b)}"
    for key in sorted(a):
        x, y = np.asarray(a[key]), np.asarray(b[key])
        if x.dtype != y.dtype or x.shape != y.shape:
            return f"{key}: {x.dtype}{x.shape}, the file has {y.dtype}{y.shape}"
        if x.dtype.kind not in "fc":
            if not np.array_equal(x, y):   # text, integers: the same
                return f"{key}: {x!r}, the file has {y!r}"
            continue
        tol = rtol * (np.abs(y).max() if y.size else 0.0)
        err = np.abs(x - y)
        if (err > tol).any():
            return (f"{key}: differs by up to {err.max():.3g} (tolerance {tol:.3g}, {rtol:g} "
                    f"of its largest magnitude)")
    return None


def difference(target: Path, data: str | bytes, rtol: float = RTOL) -> str | None:
    """How the regenerated ``data`` differs from the file ``target`` beyond ``rtol``, or None.

    CSV text is compared field by field (:func:`_csv_difference`), ``.npz`` and ``.mat``
    array by array (:func:`_binary_difference`); any other file byte for byte.
    """
    if not target.exists():
        return "missing"
    if isinstance(data, str):
        return _csv_difference(data, target.read_text(), rtol)
    old = target.read_bytes()
    if target.suffix in (".npz", ".mat"):
        return _binary_difference(target.name, data, old, rtol)
    return None if data == old else "the bytes differ"


def _emit(target: Path, data: str | bytes, check: bool, rtol: float = RTOL) -> int:
    """Write ``data`` to ``target``, or with ``check`` compare (1 when it differs)."""
    if check:
        why = difference(target, data, rtol)
        if why is not None:
            print(f"differs: {target}: {why}")
            return 1
        return 0
    if isinstance(data, str):
        target.write_text(data)
    else:
        target.write_bytes(data)
    print(f"wrote {target} ({len(data.encode() if isinstance(data, str) else data)} bytes)")
    return 0


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        prog="make_data.py", description=__doc__.split("\n\n")[0].split("\n")[0],
        epilog="Give --write to (re)write problems/data/ and tests/data/measured/, or --check "
               "to compare; without either nothing is written (exit 2).")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true",
                      help="compare the regenerated data with the shipped files instead of "
                           "writing them; exit 1 when one differs")
    mode.add_argument("--write", action="store_true",
                      help="write the regenerated data over the shipped files")
    ap.add_argument("--rtol", type=float, default=RTOL,
                    help="relative tolerance of --check, of each column's largest magnitude "
                         "(default %(default)g)")
    args = ap.parse_args(argv)
    test_dir = ROOT / "tests" / "data" / "measured"
    if not args.check:
        test_dir.mkdir(parents=True, exist_ok=True)
    outputs = [(HERE / f, d) for f, d in {**build(), **build_families(), **build_seed004(),
                                          **build_seed004_family(),
                                          **build_closed_loop()}.items()]
    outputs += [(test_dir / f, d) for f, d in build_test_files().items()]
    return max((_emit(target, data, args.check, args.rtol) for target, data in outputs),
               default=0)


if __name__ == "__main__":
    raise SystemExit(main())
