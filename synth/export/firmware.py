"""``synth export --format c-loop``: a stored design's RC loop as C in a numeric format,
checked before it is written.

:func:`export_loop` runs the task's loop in the harness over the evaluation's scan (20
periods of a unit triangle, with 1e-3 measurement noise so that every frequency of the RC
path is excited), realises and rounds its stages to the format, and asks
:mod:`synth.export.fidelity` whether the rounded loop still holds the certificate and whether
the generated engine -- compiled on the host where a compiler is present, else emulated --
reproduces the harness's correction within the format's tolerance.  An export that fails
either is refused (the message names the stage and the number) unless ``force``; then its
files say, at the top, that they are uncertified.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..harness import simulate
from ..harness.signals import triangle
from ..tasks.runner import rc_chains
from .fidelity import TOLERANCE_CAP, Fidelity, assess
from .host import compile_and_run, compiler
from .loop import render_loop
from .numeric import get_format
from .rc_chain import c_identifier

__all__ = ["LoopExport", "evaluation_run", "export_loop", "PERIODS", "NOISE", "MAX_PERIOD"]

#: Periods of the evaluation's scan the export is checked over.
PERIODS = 20
#: Measurement noise (standard deviation, seeded) of that run.
NOISE = 1e-3
#: The longest period (samples) an exported loop's delay lines are built for: 2^22, the
#: longest exact period of the harness (synth.harness.almost_periodic).
MAX_PERIOD = 2 ** 22


@dataclass
class LoopExport:
    """One exported scheme.

    Attributes
    ----------
    files : dict of str to str
    fidelity : synth.export.fidelity.Fidelity
    prefix, scheme : str
    run : dict
        ``e``, ``u_t`` (None without a chain M) and ``u_rc`` of the harness.
    refused : str or None
        Why the export is not certified.
    """

    files: dict
    fidelity: Fidelity
    prefix: str
    scheme: str
    run: dict
    refused: str | None
    scan_hz: float = 0.0
    fs_hz: float = 0.0

    @property
    def samples_per_period(self) -> float:
        return self.fs_hz / self.scan_hz


def evaluation_run(task, design_dict: dict, scheme: str | None, scan_hz: float | None):
    """``(chain, run)``: the scheme's chain with its schedules over the run, and the harness's
    ``e``, ``u_t``, ``u_rc`` over :data:`PERIODS` periods of the scan.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    design_dict : dict
    scheme : str or None
        Default: the task's first.
    scan_hz : float or None
        Default: the first evaluation scan.

    Raises
    ------
    ValueError
        An unknown scheme (the message lists the known ones); a scan whose period exceeds
        :data:`MAX_PERIOD` samples.
    """
    chains = rc_chains(task, design_dict, scan_hz=scan_hz)
    name = next(iter(chains)) if scheme is None else scheme
    if name not in chains:
        raise ValueError(f"scheme: expected one of {', '.join(map(repr, chains))}, got "
                         f"{scheme!r}")
    ch = chains[name]
    period = ch.loop.fs_hz / ch.scan_hz
    if not period <= MAX_PERIOD:
        raise ValueError(f"scan_hz: a scan of {ch.scan_hz:g} Hz at {ch.loop.fs_hz:g} Hz is a "
                         f"period of {period:.4g} samples; the exported ring buffers hold at "
                         f"most {MAX_PERIOD} (a scan of at least "
                         f"{ch.loop.fs_hz / MAX_PERIOD:.3g} Hz)")
    r = triangle(1.0, ch.scan_hz, ch.loop.fs_hz, PERIODS)
    ch = rc_chains(task, design_dict, scan_hz=scan_hz, n=r.size)[name]
    noise = NOISE * np.random.default_rng(16).standard_normal(r.size)
    res = simulate(ch.loop, r, noise=noise)
    u_t = np.asarray(res.u) if ch.loop.rc_feedback else None
    return ch, {"e": np.asarray(res.e_measured), "u_t": u_t, "u_rc": np.asarray(res.u_rc)}


def _host_engine(prefix: str, title: str, fs_hz: float, chain, cc: str):
    def engine(program, target, e, u_t):
        files = render_loop(chain, prefix, title=title, fs_hz=fs_hz, program=program,
                            target=target)
        fixed = target.fmt.kind == "fixed"
        ins = (target.to_words(e), None if u_t is None else target.to_words(u_t)) if fixed \
            else (e, u_t)
        out = compile_and_run(files, prefix, target.fmt.name, *ins, cc=cc)
        return (target.from_words(out) if fixed else out), {}
    return engine


def report_lines(f: Fidelity, scheme: str, scan_hz: float) -> list[str]:
    """The export's report, as the header's comment and the CLI print it.

    Parameters
    ----------
    f : Fidelity
    scheme : str
    scan_hz : float
    """
    c = f.certificate
    return [f"export report ({f.fmt}, scheme {scheme}, checked over {PERIODS} periods of "
            f"{scan_hz:g} Hz by {f.engine}):",
            f"  certificate: rho = {c['rho_design']:.6g} designed, {c['rho_rounded']:.6g} with "
            f"the stored coefficients (worst at {c['omega']:.4g} rad/sample; largest section "
            f"pole {c['max_pole']:.6g}): {'passed' if c['passed'] else 'FAILED'}",
            f"  correction: worst deviation from the harness {f.deviation_rel:.3g} relative "
            f"({f.deviation_abs:.3g} absolute), tolerance {f.tolerance_rel:.3g} relative"
            + (f" (above the cap {TOLERANCE_CAP:g}): FAILED" if f.tolerance_rel > TOLERANCE_CAP
               else (": passed" if f.deviation_abs <= f.tolerance_abs else ": FAILED")),
            f"  (tolerance = stored coefficients' effect {f.coefficients_abs:.3g} + 8 sigma of "
            f"rounding noise {f.sigma_abs:.3g} + 2 x double vs harness {f.reference_abs:.3g})"]


def export_loop(task, design_dict: dict, *, scheme: str | None = None,
                scan_hz: float | None = None, prefix: str | None = None,
                numeric: str = "float64", cmsis: bool = False, force: bool = False,
                use_compiler: bool = True) -> LoopExport:
    """The C files of one scheme of a stored design, with the export's check.

    Parameters
    ----------
    task : synth.tasks.contract.Task
        The design's task (:func:`synth.tasks.get_task`).
    design_dict : dict
    scheme : str, optional
        Default: the task's first scheme (FDFRC, MRC, the first ``[[scheme]]``, ...).
    scan_hz : float, optional
        Default: the task's first evaluation scan.
    prefix : str, optional
        Default: :func:`c_identifier` of ``<design name>_<scheme>``.
    numeric : {"float64", "float32", "q31", "q15"}
    cmsis : bool
        Also write the biquads in CMSIS-DSP's layout (float32 and q31).
    force : bool
        Write a refused export anyway, marked uncertified.
    use_compiler : bool
        Run the compiled C where a compiler is present (else, and when False, the emulation).

    Returns
    -------
    LoopExport
        ``files`` is empty when the export is refused and not forced.

    Raises
    ------
    ValueError
        The task has no RC loop, an unknown scheme or format, a bad prefix, ``cmsis`` in a
        format CMSIS-DSP's biquads do not take.
    """
    fmt = get_format(numeric)
    if cmsis and numeric not in ("float32", "q31"):
        raise ValueError(f"cmsis: CMSIS-DSP's biquad layout is written for --numeric float32 "
                         f"(arm_biquad_cascade_df2T_f32) or q31 (arm_biquad_cascade_df1_q31), "
                         f"got {numeric!r}")
    ch, run = evaluation_run(task, design_dict, scheme, scan_hz)
    title = design_dict["problem"]["name"]
    pre = c_identifier(f"{title}_{ch.scheme}") if prefix is None else prefix
    cc = compiler() if use_compiler else None
    engine = _host_engine(pre, title, ch.loop.fs_hz, ch, cc) if cc else None
    fid = assess(ch, fmt, run["e"], run["u_t"], run["u_rc"], engine=engine)
    if engine is not None:
        fid.engine = f"the C compiled with {cc}"
    refused = fid.refusal()
    files = {}
    if refused is None or force:
        files = render_loop(ch, pre, title=title, fs_hz=ch.loop.fs_hz, program=fid.program,
                            target=fid.target, report_lines=report_lines(fid, ch.scheme,
                                                                     ch.scan_hz),
                            uncertified=refused, cmsis=cmsis)
    return LoopExport(files, fid, pre, ch.scheme, run, refused, float(ch.scan_hz),
                      float(ch.loop.fs_hz))
