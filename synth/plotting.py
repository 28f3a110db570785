"""Drawing helpers shared by every task's ``plot``: scan harmonics, certificate panel,
"not evaluated" notice."""

from __future__ import annotations

import numpy as np

__all__ = [
    "NOT_EVALUATED", "certificate_panel", "mark_harmonics", "mark_not_evaluated",
    "not_evaluated_text", "task_figure",
]

#: Text written in a panel whose data come from the evaluation when the design was not evaluated.
NOT_EVALUATED = "not evaluated (evaluate=False)"


def mark_harmonics(ax, scan_hz: float, fs_hz: float, n: int = 10, *, unit_hz: float = 1.0,
                   color: str = "0.5"):
    """Mark the first ``n`` harmonics ``k * scan_hz`` (below Nyquist) with vertical lines.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes whose x axis is frequency in units of ``unit_hz`` Hz.
    scan_hz : float
        Scan (fundamental) frequency in Hz.
    fs_hz : float
        Sampling frequency in Hz; harmonics at or above ``fs_hz / 2`` are skipped.
    n : int
        Number of harmonics, ``k = 1 .. n``.
    unit_hz : float
        Hz per unit of the x axis (``1e3`` for an axis in kHz).
    color : str
        Line colour.

    Returns
    -------
    numpy.ndarray
        The marked frequencies in Hz.

    Notes
    -----
    Repetitive control puts the sensitivity notches at the harmonics of the scan
    frequency (internal model ``1 / (1 - z^-N)``, ``N = fs_hz / scan_hz``); the marks show
    whether the notches sit where the reference has its energy.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> mark_harmonics(ax, 100.0, 1000.0, 10)
    array([100., 200., 300., 400.])
    >>> plt.close(fig)
    """
    if not (np.isfinite(scan_hz) and scan_hz > 0):
        raise ValueError(f"scan_hz: expected a positive finite frequency, got {scan_hz!r}")
    k = np.arange(1, int(n) + 1)
    f = k * float(scan_hz)
    f = f[f < fs_hz / 2]
    for i, fk in enumerate(f):
        ax.axvline(fk / unit_hz, color=color, ls=":", lw=0.6,
                   label=f"k * {scan_hz:g} Hz" if i == 0 else None)
    return f


def not_evaluated_text(design) -> str:
    """Why a design has no evaluation to draw: not asked (``evaluate=False``), the design did
    not succeed, or the problem file has no ``[evaluation]``.

    Parameters
    ----------
    design : synth.result.Design or None
        None: :data:`NOT_EVALUATED`.
    """
    if design is None or not getattr(design, "evaluated", True):
        return NOT_EVALUATED
    if not getattr(design, "success", True):
        return f"not evaluated: the design is {design.status}"
    raw = getattr(getattr(design, "problem", None), "raw", None) or {}
    if "evaluation" not in raw:
        return "not evaluated: the problem file has no [evaluation]"
    return "not evaluated: the evaluation gave nothing to draw here"


def mark_not_evaluated(ax, text: str = NOT_EVALUATED, *, design=None):
    """Write ``text`` -- or, given the ``design``, why it was not evaluated
    (:func:`not_evaluated_text`) -- in the middle of an empty panel.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    text : str
    design : synth.result.Design, optional

    Returns
    -------
    matplotlib.text.Text

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> mark_not_evaluated(ax).get_text()
    'not evaluated (evaluate=False)'
    >>> plt.close(fig)
    """
    if design is not None:
        text = not_evaluated_text(design)
    return ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center",
                   fontsize=10, color="0.3")


def _label(check) -> str:
    """A check's name and worst frequency (the bar's label adds its value and bound); its
    ``where`` record -- a measured band, a family member's file -- would crowd the panel."""
    f = check.worst_frequency_hz
    return check.name + ("" if f is None else f" @ {f:.4g} Hz")


def _normalised(value: float, bound: float) -> float:
    if bound > 0:
        return value / bound
    scale = max(abs(value), abs(bound))
    return 1.0 + (value - bound) / scale if scale > 0 else 1.0


def certificate_panel(ax, design, *, max_checks: int = 40):
    """Bar chart of every certificate check: its worst value over the verification grid
    against its bound, the worst frequency in the label.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    design : synth.Design
        Uses ``design.certificate.checks``.
    max_checks : int
        Draw at most this many checks (the smallest margins first) so the labels stay
        readable; the title says how many were left out.

    Returns
    -------
    list of str
        The y-tick labels, one per drawn check.

    Notes
    -----
    Each check is drawn as ``value / bound`` when the bound is positive, else as
    ``1 + (value - bound) / max(|value|, |bound|)``; either way a pass is a bar short of the
    dashed line at 1 (bars clipped to ``[-1, 3]``; the label has the true numbers). Bars of
    failed checks are red.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from types import SimpleNamespace
    >>> from synth.result import Certificate, Check
    >>> cert = Certificate([Check("small_gain", 0.5, 1.0, 120.0, 800)])
    >>> fig, ax = plt.subplots()
    >>> certificate_panel(ax, SimpleNamespace(certificate=cert))
    ['small_gain @ 120 Hz: 0.5 <= 1']
    >>> plt.close(fig)
    """
    cert = getattr(design, "certificate", None)
    checks = list(cert.checks) if cert is not None else []
    if not checks:
        mark_not_evaluated(ax, "no certificate checks")
        ax.set(title="certificate")
        return []
    order = sorted(range(len(checks)), key=lambda i: (np.nan_to_num(checks[i].margin,
                                                                    nan=-np.inf)))
    drawn = sorted(order[:max_checks])
    labels, x, colors = [], [], []
    for i in drawn:
        c = checks[i]
        val = float(c.value) if c.value is not None else np.nan
        x.append(_normalised(val, float(c.bound)))
        colors.append("tab:green" if c.passed else "tab:red")
        labels.append(f"{_label(c)}: {val:.3g} <= {c.bound:.3g}")
    y = np.arange(len(drawn))
    xs = np.clip(np.nan_to_num(np.asarray(x, dtype=float), nan=0.0), -1.0, 3.0)
    ax.barh(y, xs, color=colors, height=0.6)
    ax.axvline(1.0, color="k", ls="--", lw=0.8, label="bound")
    ax.set_yticks(y, labels, fontsize=6)
    ax.invert_yaxis()
    left = len(checks) - len(drawn)
    ax.set(xlabel="worst value relative to bound (pass < 1)",
           title="certificate checks vs bound" + (f" ({left} more not shown)" if left else ""))
    return labels


def task_figure(nrows: int, ncols: int, *, certificate: bool, figsize=(11, 8), cert_height=0.6,
                **kwargs):
    """A figure with an ``nrows x ncols`` grid of panels and, when ``certificate``, one more
    full-width row below for :func:`certificate_panel`.

    Parameters
    ----------
    nrows, ncols : int
        The task's own panel grid.
    certificate : bool
        Add the certificate row.
    figsize : tuple of float
        Size without the certificate row; the row adds ``cert_height`` of a panel height.
    cert_height : float
        Height of the certificate row relative to a panel row.
    **kwargs
        Passed to :func:`matplotlib.pyplot.figure` (e.g. ``constrained_layout=True``).

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : numpy.ndarray of Axes, shape ``(nrows, ncols)``
    cert_ax : Axes or None
        The certificate panel (the last axes of the figure), ``None`` without it.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> fig, axes, cax = task_figure(2, 2, certificate=True)
    >>> axes.shape, len(fig.axes), fig.axes[-1] is cax
    ((2, 2), 5, True)
    >>> plt.close(fig)
    """
    import matplotlib.pyplot as plt

    rows = nrows + (1 if certificate else 0)
    w, h = figsize
    ratios = [1.0] * nrows + ([cert_height] if certificate else [])
    fig = plt.figure(figsize=(w, h * sum(ratios) / nrows), **kwargs)
    gs = fig.add_gridspec(rows, ncols, height_ratios=ratios)
    axes = np.empty((nrows, ncols), dtype=object)
    for i in range(nrows):
        for j in range(ncols):
            axes[i, j] = fig.add_subplot(gs[i, j])
    cert_ax = fig.add_subplot(gs[nrows, :]) if certificate else None
    return fig, axes, cert_ax
