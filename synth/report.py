"""The "paper vs synth" table of the README, generated from the designs.

Every row pairs a number the seed publishes (with its table, figure or
equation) with the same quantity computed by synth from the shipped problem
files, and the tolerance the tests hold it to.  The table in README.md is
produced by::

    python -m synth.report --write README.md

and ``tests/test_readme.py`` regenerates it and compares, so the README can
never disagree with the code.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ROWS", "Row", "render_table", "render_keys", "replace_block", "compute_designs"]

TABLE = "paper-vs-synth"
KEYS = "problem-keys"
_UNITS = {"_hz": "Hz", "_rad_s": "rad/s", "_um": "µm", "_nm": "nm", "_s": "s", "_pct": "%",
          "_db": "dB", "_ms": "ms"}


@dataclass(frozen=True)
class Row:
    """One comparison.

    Attributes
    ----------
    needs : tuple of str
        Problem-file stems whose designs the row reads (the row is shown when all are present).
    source : str
        Seed file and table / figure / equation.
    quantity : str
    paper : float or None
        The seed's number (``None`` when the seed gives a relation, not a number).
    get : callable
        ``designs -> float``: the same quantity from the designs' ``to_dict()``.
    tolerance : str
        How close it must be, in words.
    within : callable or None
        ``(paper, ours, designs) -> bool``; ``None`` for a comparison with no tolerance
        (the seed's number depends on data it does not publish).
    fmt : str
        Format of both numbers.
    """

    needs: tuple[str, ...]
    source: str
    quantity: str
    paper: float | None
    get: Callable[[dict], float]
    tolerance: str
    within: Callable[[float | None, float, dict], bool] | None
    fmt: str = ".3g"


def rel(x: float):
    """Within ``x`` relative of the paper's number."""
    return lambda p, o, _: abs(o - p) <= x * abs(p)


def absol(x: float):
    """Within ``x`` of the paper's number."""
    return lambda p, o, _: abs(o - p) <= x


def factor(x: float):
    """Within a factor ``x`` of the paper's number (hardware against a model)."""
    return lambda p, o, _: p / x <= o <= p * x


def _scan_entry(d: dict, scan_hz: float) -> dict:
    """The ``evaluation.scans`` entry nearest ``scan_hz`` (Table II lists 1538.5 for fs/32.5)."""
    return min(d["evaluation"]["scans"], key=lambda s: abs(s["scan_hz"] - scan_hz))


def _vfd(scan_hz, scheme, key, stem="fractional_rc"):
    return lambda ds: _scan_entry(ds[stem], scan_hz)["schemes"][scheme][key]


def _mrc(scan, scheme, key):
    return lambda ds: ds["mrc_lowpass"]["evaluation"]["tracking"][scan][scheme][key]


def _crc(stem, f_p):
    rows = lambda ds: [t for t in ds[stem]["evaluation"]["tracking"]  # noqa: E731
                       if t["f_p_hz"] == f_p and t.get("k_T_source", "design") == "design"]
    return rows


ROWS: list[Row] = []
# -- seed 000 (vfd) -----------------------------------------------------------------------
for _scheme, _db in (("RC", -22.0), ("LIFRC", -45.0), ("FDFRC", -60.0)):
    ROWS.append(Row(("fractional_rc",), "seed 000 Fig. 6", f"\\|S\\| {_scheme} at 1100 Hz (dB)",
                    _db, _vfd(1100.0, _scheme, "sensitivity_db"), "±3 dB", absol(3.0)))
_TABLE2 = {1100: (2.241, 0.444, 0.226), 1200: (1.845, 0.522, 0.350), 1300: (2.709, 0.582, 0.328),
           1400: (1.999, 0.722, 0.510), 1500: (2.375, 0.789, 0.536),
           1538.5: (3.585, 0.815, 0.495), 1587.3: (3.754, 0.847, 0.505)}
for _f, _vals in _TABLE2.items():
    for _scheme, _p in zip(("RC", "LIFRC", "FDFRC"), _vals, strict=True):
        ROWS.append(Row(("fractional_rc",), "seed 000 Table II",
                        f"e_rms {_scheme} at {_f:g} Hz (%)", _p, _vfd(_f, _scheme, "e_rms_pct"),
                        "±40 % (hardware vs model)", rel(0.40)))
ROWS.append(Row(
    ("fractional_rc", "fractional_rc_wideband"), "seed 000 Table II, beyond",
    "e_rms FDFRC at 1587.3 Hz, wideband F(z,d), L = 6 (%)", 0.505,
    _vfd(1587.3, "FDFRC", "e_rms_pct", "fractional_rc_wideband"),
    "below the paper's F(z,d) on the same model",
    lambda p, o, ds: o < _vfd(1587.3, "FDFRC", "e_rms_pct")(ds)))
# -- seed 001 (mrc_lowpass) ---------------------------------------------------------------
ROWS.append(Row(("mrc_lowpass",), "seed 001 Sec. III-C", "q(z) cutoff (kHz)", 9.1,
                lambda ds: ds["mrc_lowpass"]["design"]["cutoff_hz"] / 1e3,
                "±10 % (Δp, λ, ω_h unpublished)", rel(0.10)))
ROWS.append(Row(("mrc_lowpass",), "seed 001 eq. (21), beyond",
                "general 17-tap zero-phase FIR q cutoff (kHz)", 9.1,
                lambda ds: ds["mrc_lowpass"]["design"]["fir"]["cutoff_hz"] / 1e3,
                ">= the (a z^-1 + b + a z)^i family's best",
                lambda p, o, ds: o * 1e3 >= ds["mrc_lowpass"]["design"]["cutoff_hz"]))
for _scan, _vals in {"50": (98.3, 2.7, 2.1), "500": (610.3, 2.8, 2.8),
                     "1000": (660.8, 7.6, 6.2)}.items():
    for _scheme, _p in zip(("PI", "CRC", "MRC"), _vals, strict=True):
        ROWS.append(Row(("mrc_lowpass",), "seed 001 Table I", f"e_rms {_scheme} at {_scan} Hz (nm)",
                        _p, _mrc(_scan, _scheme, "e_rms_nm"), "×2 (hardware vs model)",
                        factor(2.0)))
# -- seed 003 (continuous_rc) -------------------------------------------------------------
for _stem, _law, _ki, _fc in (("continuous_rc", "PI", 8380.0, 744.0),
                              ("continuous_rc_analog", "I", 11700.0, 495.0)):
    ROWS.append(Row((_stem,), "seed 003 Table 2", f"{_law} law k_i*", _ki,
                    lambda ds, s=_stem: ds[s]["design"]["k_i"], "±1 %", rel(0.01), ".4g"))
    ROWS.append(Row((_stem,), "seed 003 Table 2", f"{_law} law ω_c*/2π (Hz)", _fc,
                    lambda ds, s=_stem: ds[s]["design"]["omega_c_rad_s"] / (2 * math.pi),
                    "±1 %", rel(0.01), ".4g"))
for _stem, _law, _kt, _ft in (("continuous_rc", "PI", 0.41, 580.0),
                              ("continuous_rc_analog", "I", 0.24, 530.0)):
    ROWS.append(Row((_stem,), "seed 003 Table 3", f"{_law} law k_T*", _kt,
                    lambda ds, s=_stem: ds[s]["design"]["k_T"],
                    "none: depends on the seed's unpublished w_G", None))
    ROWS.append(Row((_stem,), "seed 003 Table 3", f"{_law} law ω_T*/2π (Hz)", _ft,
                    lambda ds, s=_stem: ds[s]["design"]["omega_T_rad_s"] / (2 * math.pi),
                    "none: depends on the seed's unpublished w_G", None))
    ROWS.append(Row((_stem,), "seed 003 eq. (22)", f"{_law} law J_T* (< 1 required)", None,
                    lambda ds, s=_stem: ds[s]["design"]["J_T"], "< 1",
                    lambda p, o, _: o < 1.0))
for _f, _d in ((25.0, 307.709), (50.0, 308.076), (100.0, 308.384), (200.0, 308.982),
               (400.0, 309.129)):
    ROWS.append(Row(("continuous_rc",), "seed 003 Table 4", f"δ* at {_f:g} Hz (µs)", _d,
                    lambda ds, f=_f: 1e6 * next(x["delta_s"] for x in
                                                ds["continuous_rc"]["design"]["delta_s"]
                                                if x["f_p_hz"] == f),
                    "±1.5 %", rel(0.015), ".6g"))
ROWS.append(Row(("continuous_rc",), "seed 003 Table 5", "RC relative RMSE at 25 Hz, 27 µm (%)",
                0.013, lambda ds: _crc("continuous_rc", 25.0)(ds)[0]["rmse_rel_pct"],
                "< 0.1 %", lambda p, o, _: o < 0.1))
for _f, _p, _need in ((25.0, 12 / 0.013, 100.0), (200.0, 110 / 0.55, 10.0)):
    ROWS.append(Row(("continuous_rc",), "seed 003 Table 5",
                    f"RMSE improvement of RC over PI alone at {_f:g} Hz (×)", _p,
                    lambda ds, f=_f: _crc("continuous_rc", f)(ds)[0]["rmse_improvement"],
                    f">= {_need:g}×", lambda p, o, _, n=_need: o >= n))
# -- seed 004 (fir_inverse) ---------------------------------------------------------------
ROWS.append(Row(("mimo_fir_inverse",), "seed 004 Sec. V, Fig. 4",
                "smallest cross-coupling reduction at the first resonance (dB)", 50.0,
                lambda ds: ds["mimo_fir_inverse"]["evaluation"]["cross_coupling_reduction_db"],
                ">= 50 dB (seed: 50-100 dB)", lambda p, o, _: o >= 50.0))
ROWS.append(Row(("mimo_fir_inverse",), "seed 004 Fig. 4", "worst diagonal error in band (dB)",
                None, lambda ds: ds["mimo_fir_inverse"]["evaluation"]["diag_error_db"],
                "<= 1 dB", lambda p, o, _: o <= 1.0))
for _axis, _out, (_ol, _ff) in (("u_z", "z", (4.5, 1.8)), ("u_theta_x", "θ_x", (4.9, 2.8)),
                                ("u_theta_y", "θ_y", (5.5, 3.1))):
    for _kind, _p in (("ol", _ol), ("ff", _ff)):
        ROWS.append(Row(
            ("mimo_fir_inverse",), "seed 004 Table I",
            f"{_out} {'open loop' if _kind == 'ol' else 'feedforward'} e_rms, 20 Hz, "
            "with hysteresis (%)", _p,
            lambda ds, a=_axis, k=_kind: ds["mimo_fir_inverse"]["evaluation"][
                "tracking_hysteresis"][a][f"{k}_e_rms_pct"],
            "×2 (stand-in plant)", factor(2.0)))
# -- compose (the compose task: parts of every seed in one loop) ------------------------
_CF = "compose_fractional_fir_inverse"
_CM = "compose_mrc_fractional"
ROWS.append(Row((_CF,), "seed 000 Table II / beyond the paper",
                "FIR inverse + combined F(z,d), e_rms at 1587.3 Hz (%)", 0.505,
                _vfd(1587.3, "FIRinv+F(z,d)", "e_rms_pct", _CF),
                "target <= 0.10 % (folded harmonics above fs/2 bound a one-period RC)",
                lambda p, o, _: o <= 0.10))
ROWS.append(Row((_CF,), "beyond the paper", "same, worst combined-loop small gain", None,
                _vfd(1587.3, "FIRinv+F(z,d)", "small_gain_max", _CF), "<= 0.95",
                lambda p, o, _: o <= 0.95))
ROWS.append(Row((_CF,), "seed 000 Table II / beyond the paper",
                "FIR inverse + F(z,d), two-period internal model, e_rms at 1587.3 Hz (%)", 0.505,
                _vfd(1587.3, "FIRinv+F(z,d), 2 periods", "e_rms_pct", _CF), "target <= 0.10 %",
                lambda p, o, _: o <= 0.10))
ROWS.append(Row((_CM,), "seed 001 at 1100 Hz / beyond the paper",
                "MRC with F(z,d) supplying the fractional delay, e_rms (%)", None,
                _vfd(1100.0, "MRC+F(z,d)", "e_rms_pct", _CM), "below MRC with N rounded",
                lambda p, o, ds: o < _vfd(1100.0, "MRC rounded", "e_rms_pct", _CM)(ds)))


def render_table(designs: dict[str, dict], rows: list[Row] = ROWS) -> str:
    """Markdown table of ``rows`` for the designs present (keyed by problem-file stem).

    Examples
    --------
    >>> row = Row(("toy",), "seed 000 eq. (0)", "answer", 42.0, lambda ds: ds["toy"]["x"],
    ...           "±1", absol(1.0))
    >>> print(render_table({"toy": {"x": 42.5}}, [row]).splitlines()[2])
    | seed 000 eq. (0) | answer | 42 | 42.5 | ±1 | yes |
    """
    lines = ["| source | quantity | paper | synth | tolerance | within |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        if not all(n in designs for n in r.needs):
            continue
        ours = float(r.get(designs))
        paper = "—" if r.paper is None else format(r.paper, r.fmt)
        if r.within is None:
            ok = "n/a"
        else:
            ok = "yes" if r.within(r.paper, ours, designs) else "**no**"
        lines.append(f"| {r.source} | {r.quantity} | {paper} | {format(ours, r.fmt)} | "
                     f"{r.tolerance} | {ok} |")
    return "\n".join(lines)


def _unit(key: str) -> str:
    leaf = key.rsplit(".", 1)[-1]
    for suffix, unit in _UNITS.items():
        if leaf.endswith(suffix):
            return unit
    return ""


def _show(v) -> str:
    if isinstance(v, str) and v != "required":
        return repr(v)
    if isinstance(v, float):
        return format(v, "g")
    return "none" if v is None else str(v)


def render_keys(problems_dir: Path) -> str:
    """Markdown reference of every key the shipped problem files are read with.

    Generated by logging each :class:`~synth.reader.Reader` access while loading every
    ``*.toml`` in ``problems_dir``, grouped by task: the key path, type, unit (from the
    key's suffix), default (``required`` when it must be given) and constraints.
    """
    from .problem import load_problem

    by_task: dict[str, dict[str, tuple]] = {}
    files: dict[str, list[str]] = {}
    for f in sorted(Path(problems_dir).glob("*.toml")):
        log: list = []
        prob = load_problem(f, log=log)
        files.setdefault(prob.task, []).append(f.name)
        keys = by_task.setdefault(prob.task, {})
        for key, kind, default, constraint in log:
            keys.setdefault(key, (kind, default, constraint))
    out = []
    for task in sorted(by_task):
        out.append(f"**`{task}`** ({', '.join(f'`problems/{n}`' for n in files[task])})\n")
        out.append("| key | type | unit | default | constraint |")
        out.append("|---|---|---|---|---|")
        for key, (kind, default, constraint) in by_task[task].items():
            out.append(f"| `{key}` | {kind} | {_unit(key)} | {_show(default)} | {constraint} |")
        out.append("")
    return "\n".join(out).rstrip()


def _markers(name: str) -> tuple[str, str]:
    return (f"<!-- {name}:start (generated by `python -m synth.report --write README.md`) -->",
            f"<!-- {name}:end -->")


def replace_block(text: str, name: str, content: str) -> str:
    """Put ``content`` between the ``name`` generated-block markers of ``text``.

    Examples
    --------
    >>> t = "a\\n" + "\\n".join(_markers("x")) + "\\nb"
    >>> replace_block(t, "x", "NEW").splitlines()[2]
    'NEW'
    """
    start, end = _markers(name)
    pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise ValueError(f"README has no {name} block markers")
    return pattern.sub(lambda _: f"{start}\n{content}\n{end}", text)


def extract_block(text: str, name: str) -> str:
    """The content of the ``name`` generated block of ``text``."""
    start, end = _markers(name)
    m = re.search(re.escape(start) + r"\n(.*?)\n" + re.escape(end), text, re.S)
    if not m:
        raise ValueError(f"README has no {name} block markers")
    return m.group(1)


def compute_designs(problems_dir: Path) -> dict[str, dict]:
    """Design every problem file (with evaluation) and return ``{stem: to_dict()}``."""
    from .synthesize import synthesize

    return {p.stem: synthesize(p).to_dict() for p in sorted(Path(problems_dir).glob("*.toml"))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m synth.report", description=__doc__.split("\n")[0])
    ap.add_argument("--problems", default="problems", help="directory of problem files")
    ap.add_argument("--designs", default=None,
                    help="read stored designs (synth batch --out DIR) instead of designing")
    ap.add_argument("--write", default=None, help="rewrite the block in this README")
    args = ap.parse_args(argv)
    if args.designs:
        designs = {p.stem: json.loads(p.read_text()) for p in Path(args.designs).glob("*.json")}
    else:
        designs = compute_designs(Path(args.problems))
    table = render_table(designs)
    keys = render_keys(Path(args.problems))
    if args.write:
        path = Path(args.write)
        text = replace_block(path.read_text(), TABLE, table)
        path.write_text(replace_block(text, KEYS, keys))
    else:
        sys.stdout.write(table + "\n\n" + keys + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
