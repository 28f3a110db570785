"""The ``[controller]`` table: the baseline controller RC plugs into, any LTI one.

A lab's stage runs whatever controller it runs; the papers' PI is one form among several::

    [controller]                      # the papers' PI, C(z) = kp + ki Ts/(z - 1) (default)
    kp = 0.1
    ki = 6000.0

    [controller]                      # a transfer function in z^-1 (b0 + b1 z^-1 + ...)
    kind = "tf"
    num = [0.1, 0.02]                 # the PI above: (0.1 + 0.02 z^-1)/(1 - z^-1)
    den = [1.0, -1.0]

    [controller]                      # designed in s, discretised at the plant's rate
    kind = "zpk"
    domain = "s"
    zeros = [-2000.0, [-300.0, 8000.0], [-300.0, -8000.0]]   # [re, im] for complex roots
    poles = [0.0, -40000.0, [-2000.0, 8000.0], [-2000.0, -8000.0]]
    gain = 40.0
    discretize = "tustin"             # or "zoh", "matched"; tustin takes prewarp_hz
    prewarp_hz = 1500.0

    [controller]                      # a cascade: a PI, then a notch
    kind = "blocks"
    [[controller.blocks]]
    kp = 0.1
    ki = 6000.0
    [[controller.blocks]]
    kind = "sos"
    sections = [[0.9, -1.7, 0.9, 1.0, -1.6, 0.8]]   # b0 b1 b2 a0 a1 a2, in z^-1

Kinds: ``pi`` (``kp``, ``ki``), ``tf`` (``num``, ``den``: in powers of ``z^-1``, or of
``s`` in descending powers with ``domain = "s"``), ``zpk`` (``zeros``, ``poles``, ``gain``),
``sos`` (``sections``, discrete), ``ss`` (``A``, ``B``, ``C``, ``D``), ``discrete`` /
``continuous`` (``num``, ``den`` in descending powers: the table a Python system is stored
as, see :func:`synth.problem.load.load_problem`), ``blocks`` (a cascade of the others).  A
continuous controller is discretised at the plant's rate by ``discretize``: ``"tustin"``
(the bilinear map, prewarped at ``prewarp_hz`` when given), ``"zoh"`` (exact sampling of the
factored system, :func:`synth.factored.zoh_zpk`) or ``"matched"`` (poles and zeros mapped by
``exp(s Ts)``, the zeros at infinity to ``z = -1``, the gain matched at DC, or at fs/100 when
a pole or zero sits at ``s = 0``).  Every form is kept as zeros, poles and gain: the baseline
loop is built and checked from them (its poles from the closed loop's state space), never
from one expanded polynomial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..factored import transmission_zeros, zoh_zpk
from ..lti import DiscreteTF, pi_controller
from .reader import Reader
from .sections import check_magnitude

__all__ = ["CONTROLLER_KINDS", "DISCRETIZE", "Controller", "baseline_controller",
           "open_loop_plant", "parse_controller"]

#: The forms of a ``[controller]`` table (``kind``; ``"pi"`` when absent).
CONTROLLER_KINDS = ("pi", "tf", "zpk", "sos", "ss", "discrete", "continuous", "blocks")
#: How a continuous controller is discretised (``discretize``).
DISCRETIZE = ("tustin", "zoh", "matched")


@dataclass(frozen=True)
class Controller:
    """A parsed baseline controller.

    Attributes
    ----------
    tf : synth.lti.DiscreteTF
        ``C(z)`` at the plant's rate (factored, except the papers' PI, which stays the exact
        :func:`synth.lti.pi_controller` of ``kp``, ``ki``).
    kind : str
        The table's ``kind``.
    description : str
        What an error message calls it (``"PI controller (kp = 0.1, ki = 6000)"``).
    kp, ki : float or None
        The PI gains (``kind = "pi"`` only).
    """

    tf: DiscreteTF
    kind: str
    description: str
    kp: float | None = None
    ki: float | None = None


def baseline_controller(controller: Controller | None, kp, ki, fs_hz: float,
                        what: str = "PI baseline loop") -> tuple[DiscreteTF, str]:
    """``(C(z), the loop's name)`` of a task's specification: its parsed ``controller``, or
    the papers' PI of ``kp``, ``ki`` (a specification built without one).

    Parameters
    ----------
    controller : Controller or None
    kp, ki : float or None
        The PI gains, used when ``controller`` is None.
    fs_hz : float
        The plant's rate.
    what : str
        The name of a PI loop (kept: it is part of the published stability check's text).

    Examples
    --------
    >>> baseline_controller(None, 0.1, 6000.0, 50e3)[1]
    'PI baseline loop'
    """
    if controller is None or controller.kind == "pi":
        tf = controller.tf if controller is not None else pi_controller(kp, ki, fs_hz)
        return tf, what
    return controller.tf, f"baseline loop with the {controller.description}"


def open_loop_plant(plant, controller: Controller):
    """``plant`` with every closed-loop measurement (``loop = "closed"``) turned into the
    plant's own response with the controller that ran
    (:func:`synth.measured.closed_loop.open_loop_from_closed`); others unchanged.

    Parameters
    ----------
    plant : Plant
        A model, a measurement, a family, or a model with measurements.
    controller : Controller
        The parsed ``[controller]``: the loop the closed-loop data were measured in.
    """
    from ..measured.closed_loop import open_loop_from_closed
    from ..measured.family import MeasuredFamily, measurements_of
    from ..measured.response import MeasuredResponse
    from ..plant import ModelWithMeasurement

    members = measurements_of(plant)
    if not any(m.loop == "closed" for m in members):
        return plant
    new = [open_loop_from_closed(m, controller.tf) if m.loop == "closed" else m
           for m in members]
    if isinstance(plant, MeasuredResponse):
        return new[0]
    if isinstance(plant, MeasuredFamily):
        return MeasuredFamily(new, key=plant.key, fit_options=plant.fit_options)
    if isinstance(plant, ModelWithMeasurement):
        return ModelWithMeasurement(plant.model, new if len(new) > 1 else new[0])
    return plant


def parse_controller(r: Reader, fs_hz: float) -> Controller:
    """Parse a ``[controller]`` table (the module docstring lists the forms).

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The ``controller`` table.
    fs_hz : float
        The plant's sampling rate: the controller's, and the rate a continuous one is
        discretised at.

    Returns
    -------
    Controller

    Raises
    ------
    synth.ProblemError
        Naming the key: an unknown kind, bad coefficients, an improper controller, a
        ``discretize`` on a discrete one, another sampling rate.

    Examples
    --------
    >>> c = parse_controller(Reader({"kp": 0.1, "ki": 6000.0}, "<dict>", "controller"), 50e3)
    >>> c.kind, c.tf.den.tolist()
    ('pi', [1.0, -1.0])
    >>> t = {"kind": "tf", "num": [0.1, 0.02], "den": [1.0, -1.0]}   # in z^-1
    >>> c2 = parse_controller(Reader(t, "<dict>", "controller"), 50e3)
    >>> bool(np.allclose(c2.tf.frequency_response([0.3]), c.tf.frequency_response([0.3])))
    True
    """
    kind = r.str("kind", "pi", choices=CONTROLLER_KINDS)
    if kind == "pi":
        kp, ki = r.float("kp"), r.float("ki", nonneg=True)
        r.finish()
        pi = pi_controller(kp, ki, fs_hz)
        check_magnitude(r, pi.zpk(), "the PI controller's gain and roots")
        return Controller(pi, "pi", f"PI controller (kp = {kp:g}, ki = {ki:g})", kp, ki)
    if kind == "blocks":
        parts = [_block(b, fs_hz) for b in r.sections("blocks")]
        r.finish()
        if not parts:
            raise r.error("blocks", "expected at least one [[controller.blocks]] table")
        zeros = np.concatenate([p[0] for p in parts])
        poles = np.concatenate([p[1] for p in parts])
        gain = float(np.prod([p[2] for p in parts]))
        names = ", ".join(p[3] for p in parts)
        return _finish(r, "blocks", (zeros, poles, gain), fs_hz, f"controller cascade ({names})")
    z, p, k, what = _block(r, fs_hz, kind=kind)
    return _finish(r, kind, (z, p, k), fs_hz, f"{what} controller")


def _finish(r: Reader, kind: str, zpk, fs_hz: float, description: str) -> Controller:
    """The :class:`Controller` of ``zpk``, refused when improper."""
    zeros, poles, gain = zpk
    if zeros.size > poles.size:
        raise r.error(None, f"expected a proper controller (no more zeros than poles), got "
                            f"{zeros.size} zeros and {poles.size} poles")
    if not (np.isfinite(gain) and gain != 0):
        raise r.error(None, f"expected a finite non-zero gain, got {gain!r}")
    check_magnitude(r, zpk, "the controller's gain and roots")
    return Controller(DiscreteTF.from_zpk(zeros, poles, gain, fs_hz), kind, description)


def _block(r: Reader, fs_hz: float, kind: str | None = None):
    """``(zeros, poles, gain, name)`` of one table in the z plane (discretised if in s)."""
    own = kind is None
    if own:
        kind = r.str("kind", "pi", choices=tuple(k for k in CONTROLLER_KINDS if k != "blocks"))
    if kind == "pi":
        kp, ki = r.float("kp"), r.float("ki", nonneg=True)
        z, p, k = pi_controller(kp, ki, fs_hz).zpk()
        r.finish()
        return np.asarray(z, complex), np.asarray(p, complex), float(k), "PI"
    domain = {"continuous": "s", "discrete": "z", "sos": "z"}.get(kind) or \
        r.str("domain", "z", choices=("z", "s"))
    if kind == "discrete" and r.has("fs_hz"):
        f = r.float("fs_hz", positive=True)
        if abs(f - fs_hz) > 1e-9 * fs_hz:
            raise r.error("fs_hz", f"expected the plant's rate {fs_hz:g} Hz, got {f:g}")
    z, p, k = _READERS[kind](r, domain)
    if domain == "s":
        z, p, k = _discretize(r, (z, p, k), fs_hz)
    elif r.has("discretize"):
        raise r.error("discretize", "a discrete controller is not discretised again: remove "
                                    "discretize (or give domain = \"s\")")
    r.finish()
    return z, p, k, f"{kind} ({'continuous, ' if domain == 's' else ''}{z.size} zeros, " \
                    f"{p.size} poles)"


def _roots(r: Reader, name: str) -> np.ndarray:
    """A list of roots: numbers, or ``[re, im]`` pairs for complex ones (conjugate-closed)."""
    v = r.value(name, kind="list of numbers or [re, im] pairs",
                doc="roots; a complex root as [re, im], with its conjugate")
    if not isinstance(v, list):
        raise r.error(name, f"expected a list of roots, got {type(v).__name__}")
    out = []
    for i, x in enumerate(v):
        if isinstance(x, int | float) and not isinstance(x, bool):
            out.append(complex(x))
        elif isinstance(x, list) and len(x) == 2 and all(
                isinstance(y, int | float) and not isinstance(y, bool) for y in x):
            out.append(complex(x[0], x[1]))
        else:
            raise r.error(name, f"index {i}: expected a number or [re, im], got {x!r}")
    roots = np.asarray(out, dtype=complex)
    if not np.all(np.isfinite(roots)):
        raise r.error(name, "expected finite roots")
    lone = [x for x in roots if abs(x.imag) > 0
            and np.min(np.abs(roots - np.conj(x))) > 1e-9 * max(1.0, abs(x))]
    if lone:
        raise r.error(name, f"expected conjugate pairs, {lone[0]} has no conjugate")
    return roots


def _poly_zpk(r: Reader, num, den, name="num"):
    """Zeros, poles and gain of ``num/den`` (descending powers)."""
    num, den = np.trim_zeros(np.asarray(num, float), "f"), np.trim_zeros(np.asarray(den, float),
                                                                          "f")
    if num.size == 0 or den.size == 0:
        raise r.error(name if num.size == 0 else "den", "expected a non-zero polynomial")
    return np.roots(num).astype(complex), np.roots(den).astype(complex), num[0] / den[0]


def _read_tf(r: Reader, domain: str):
    b, a = r.floats("num", min_length=1), r.floats("den", min_length=1)
    if domain == "z":  # b0 + b1 z^-1 + ...: times z^n, n the longer's degree
        n = max(b.size, a.size)
        b, a = np.pad(b, (0, n - b.size)), np.pad(a, (0, n - a.size))
    return _poly_zpk(r, b, a)


def _read_plain(r: Reader, domain: str):
    return _poly_zpk(r, r.floats("num", min_length=1), r.floats("den", min_length=1))


def _read_zpk(r: Reader, domain: str):
    return _roots(r, "zeros"), _roots(r, "poles"), r.float("gain")


def _read_sos(r: Reader, domain: str):
    rows = r.matrix("sections")
    z, p, k = [], [], 1.0
    for i, s in enumerate(rows):
        s = np.asarray(s, float).ravel()
        if s.size != 6 or s[3] == 0:
            raise r.error("sections", f"row {i}: expected [b0, b1, b2, a0, a1, a2] with "
                                      f"a0 != 0, got {s.tolist()}")
        # b(z^-1)/a(z^-1) = (b0 z^2 + b1 z + b2)/(a0 z^2 + a1 z + a2): b0 = 0 is a delay
        zi, pi, ki = _poly_zpk(r, s[:3], s[3:], "sections")
        z, p, k = z + list(zi), p + list(pi), k * ki
    return np.asarray(z, complex), np.asarray(p, complex), float(k)


def _read_ss(r: Reader, domain: str):
    A = np.atleast_2d(np.asarray(r.matrix("A"), float))
    n = A.shape[0]
    B = np.asarray(r.matrix("B"), float).reshape(n, 1) if n else np.zeros((0, 1))
    C = np.asarray(r.matrix("C"), float).reshape(1, n) if n else np.zeros((1, 0))
    D = np.asarray(r.matrix("D"), float).reshape(1, 1)
    if A.shape != (n, n):
        raise r.error("A", f"expected a square matrix, got shape {A.shape}")
    zeros, poles = transmission_zeros(A, B, C, D), np.linalg.eigvals(A).astype(complex)
    x0 = 1j if domain == "s" else np.exp(1j)  # a point away from the roots: the gain
    h = (C @ np.linalg.solve(x0 * np.eye(n) - A, B) + D)[0, 0] if n else D[0, 0]
    k = h * np.prod(x0 - poles) / np.prod(x0 - zeros)
    return zeros, poles, float(k.real)


_READERS = {"tf": _read_tf, "discrete": _read_plain, "continuous": _read_plain,
            "zpk": _read_zpk, "sos": _read_sos, "ss": _read_ss}


def _discretize(r: Reader, zpk, fs_hz: float):
    """A continuous ``(zeros, poles, gain)`` mapped to the z plane by ``discretize``."""
    method = r.str("discretize", "tustin", choices=DISCRETIZE)
    z, p, k = np.asarray(zpk[0], complex), np.asarray(zpk[1], complex), float(zpk[2])
    if z.size > p.size:  # improper: no causal discretisation (tustin/matched add no poles)
        key = next((n for n in ("zeros", "num") if r.has(n)), None)
        raise r.error(key, f"expected a proper continuous controller (at most as many zeros "
                           f"as poles), got {z.size} zeros and {p.size} poles")
    ts = 1.0 / fs_hz
    if method == "zoh":
        if r.has("prewarp_hz"):
            raise r.error("prewarp_hz", "only for discretize = \"tustin\"")
        zz, pz, kz = zoh_zpk(z, p, k, ts)
        return np.asarray(zz, complex), np.asarray(pz, complex), float(kz)
    if method == "matched":
        if r.has("prewarp_hz"):
            raise r.error("prewarp_hz", "only for discretize = \"tustin\"")
        zz = np.concatenate([np.exp(z * ts), -np.ones(p.size - z.size)])
        pz = np.exp(p * ts)
        at_zero = np.any(np.abs(np.concatenate([z, p])) < 1e-12 * fs_hz)
        w = 2 * np.pi * fs_hz / 100 if at_zero else 0.0
        hs = k * np.prod(1j * w - z) / np.prod(1j * w - p)
        x = np.exp(1j * w * ts)
        hz = np.prod(x - zz) / np.prod(x - pz)
        return zz, pz, float(np.abs(hs) / np.abs(hz) * np.sign((hs / hz).real or 1.0))
    c = 2.0 * fs_hz
    f = r.float("prewarp_hz", None, positive=True)
    if f is not None:
        if not f < fs_hz / 2:
            raise r.error("prewarp_hz", f"expected a frequency below fs/2 = {fs_hz / 2:g} Hz, "
                                        f"got {f:g}")
        c = 2 * np.pi * f / np.tan(np.pi * f / fs_hz)
    if np.any(np.isclose(np.concatenate([z, p]), c)):
        raise r.error("discretize", f"a root at s = {c:g} maps to infinity under tustin")
    zz = np.concatenate([(c + z) / (c - z), -np.ones(p.size - z.size)])
    pz = (c + p) / (c - p)
    kz = k * np.prod(c - z) / np.prod(c - p)
    return zz, pz, float(np.real(kz))
