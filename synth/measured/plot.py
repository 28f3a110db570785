"""A picture of a measured stage: every member's data against the fit or the model.

:func:`plot_measured` draws what a design on data rests on: the measured response of each
member of a plant (:func:`synth.measured.family.measurements_of`), its uncertainty discs, the model
beside it and the rational fit a design made of it (``design.values["model_fit"]``,
:func:`synth.measured.fit.fit_model`), with the fit's relative error over its band.

The frequency axis
    Logarithmic for continuous-time data (the stage of Eielsen et al. [1]_: decades of
    frequency) and for discrete data on a log-spaced grid (the steps of ``log f`` vary less,
    relative to their mean, than the steps of ``f``); linear otherwise (an analyser's uniform
    grid up to Nyquist, ``problems/data``).  A log axis leaves out the points at 0 Hz.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plotting import task_figure
from .family import measurements_of
from .fit import model_of_fit

__all__ = ["design_fit", "log_spaced", "measured_plant", "plot_measured"]

_DENSE = 1000   # points of a model's line
_FLOOR_DB = 20.0  # a disc reaching 0 is drawn down to this far below the member's least |H|


def log_spaced(frequency_hz) -> bool:
    """Whether a grid is log-spaced: its positive points' ``log f`` steps vary less
    (relative spread ``ptp / mean``) than its ``f`` steps.

    Parameters
    ----------
    frequency_hz : array_like
        The grid, Hz.

    Examples
    --------
    >>> log_spaced(np.geomspace(1.0, 1e4, 50)), log_spaced(np.linspace(0.0, 25e3, 501))
    (True, False)
    """
    f = np.asarray(frequency_hz, dtype=float)
    pos = f[f > 0]
    if pos.size < 3:
        return False
    d_lin, d_log = np.diff(f), np.diff(np.log(pos))
    return bool(np.ptp(d_log) / np.mean(d_log) < np.ptp(d_lin) / np.mean(d_lin))


def measured_plant(problem):
    """The plant of a loaded problem that has measurements, or ``None``.

    ``problem.spec.plant`` when it is measured (:func:`synth.measured.family.measurements_of`), else
    the spec itself when it holds the measurements (fir_inverse: its ``plant`` is the
    stand-in, ``spec.measurements`` the data).

    Parameters
    ----------
    problem : synth.problem.load.Problem
        A loaded problem.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> m = MeasuredResponse([0.0, 100.0], [1.0, 0.9], fs_hz=1000.0)
    >>> measured_plant(SimpleNamespace(spec=SimpleNamespace(plant=m))) is m
    True
    >>> g = DiscreteTF([0.5], [1.0, -0.5], 1000.0)
    >>> print(measured_plant(SimpleNamespace(spec=SimpleNamespace(plant=g))))
    None
    """
    spec = problem.spec
    for obj in (getattr(spec, "plant", None), spec):
        if obj is not None and measurements_of(obj):
            return obj
    return None


def design_fit(design) -> dict | None:
    """The rational fit a design made of its data: ``values["model_fit"]``, else
    ``evaluation["model_fit"]`` (continuous_rc's simulation model), else ``None``.

    Parameters
    ----------
    design : synth.result.Design
        A design (its ``values`` and ``evaluation``).
    """
    return design.values.get("model_fit") or (design.evaluation or {}).get("model_fit")


def _omega(f_hz, fs_hz):
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    return w if fs_hz is None else w / fs_hz


def _db(x):
    return 20 * np.log10(np.abs(x))


def _phase_deg(H, ref=None):
    """Unwrapped phase in degrees; shifted by a multiple of 360 to start near ``ref``."""
    p = np.degrees(np.unwrap(np.angle(H)))
    if ref is not None and p.size:
        p = p - 360.0 * np.round((p[0] - ref) / 360.0)
    return p


def _name(m) -> str:
    return Path(str(m.source)).name


def _check_rate(what, fs_hz, data_fs, source):
    if (fs_hz is None) != (data_fs is None) or (
            fs_hz is not None and not np.isclose(fs_hz, data_fs)):
        rate = "continuous time" if fs_hz is None else f"fs = {fs_hz:g} Hz"
        data = "continuous time" if data_fs is None else f"fs = {data_fs:g} Hz"
        raise ValueError(f"{what}: expected a model at the data's rate ({data}, {source}), "
                         f"got {rate}")


def _grid(lo, hi, log):
    if log:
        return np.geomspace(max(lo, hi * 1e-9), hi, _DENSE)
    return np.linspace(lo, hi, _DENSE)


def _fitted_index(fit, members) -> int:
    k = (fit.get("fitted_member") or {}).get("index")
    if k is None:
        return 0
    if not 1 <= int(k) <= len(members):
        raise ValueError(f"fit: fitted_member index {k} is not a member (1..{len(members)})")
    return int(k) - 1


def plot_measured(plant, *, fit: dict | None = None, model=None, figsize=(10, 9)):
    """Draw a plant's measurements against the fit a design made and the model.

    Parameters
    ----------
    plant : Plant
        Anything with measurements (:func:`synth.measured.family.measurements_of`): a
        :class:`~synth.measured.response.MeasuredResponse`, a
        :class:`~synth.measured.family.MeasuredFamily` or a
        :class:`~synth.plant.ModelWithMeasurement`.
    fit : dict, optional
        A rational fit's :meth:`~synth.measured.fit.FittedModel.to_dict` (a design's
        ``values["model_fit"]``, or continuous_rc's ``evaluation["model_fit"]``): its model
        (:func:`~synth.measured.fit.model_of_fit`) is drawn over its ``band_hz`` (shaded),
        against its fitted member (``fitted_member``, else the first).  SISO only.
    model : DiscreteTF or ContinuousTF, optional
        A model at the data's rate, drawn over the measured band (e.g. ``plant.model``).
        SISO only.
    figsize : tuple of float
        Size of the figure.

    Returns
    -------
    matplotlib.figure.Figure
        SISO: axes 0 magnitude (dB), 1 phase (deg, unwrapped), and with ``fit`` or
        ``model`` 2 the relative error ``|G - H| / |H|`` (the fit's over its band against
        its fitted member, the model's against every member).  Every member is a line
        labelled by its file name (the fitted member thicker, "(fitted)"), its discs
        ``|H| +- radius`` shaded where it has radii.  MIMO (``out x in``): one magnitude
        panel per element, row = output, column = input.  The frequency axis is in Hz, log
        or linear as the module docstring says.

    Raises
    ------
    ValueError
        ``plant`` has no measurement; ``fit`` or ``model`` for MIMO data, at another rate,
        or not a fit dict.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> from synth.plant import design_model
    >>> g = DiscreteTF([0.5], [1.0, -0.5], 1000.0)
    >>> f = np.linspace(0.0, 500.0, 51)
    >>> m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f / 1000.0), fs_hz=1000.0,
    ...                      radius=np.full(51, 0.01), source="stage.csv")
    >>> _, info = design_model(m, needed_for="a ZPETC inverse")
    >>> fig = plot_measured(m, fit=info)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['|H| (dB)', 'phase (deg)', '|G - H| / |H|']
    >>> line = fig.axes[0].lines[0]
    >>> line.get_label(), bool(np.allclose(line.get_ydata(), 20 * np.log10(abs(m.H))))
    ('stage.csv (fitted)', True)
    >>> plot_measured(g)
    Traceback (most recent call last):
    ...
    ValueError: plant: expected a plant with a measurement (a MeasuredResponse, a \
MeasuredFamily or a model with [plant.measured]), got DiscreteTF without one
    >>> plt.close("all")
    """
    members = _measurements(plant)
    first, fs = members[0], members[0].fs_hz
    log = fs is None or log_spaced(first.frequency_hz)
    if first.shape != (1, 1):
        _refuse_for_mimo(first, fit, model)
        return _plot_mimo(members, log, figsize)
    fit_tf, k_fit = _checked_models(fit, model, fs, first.source, members)
    fig, axes = _siso_axes(fit is not None or model is not None, figsize)
    ref = _draw_members(members, axes, log, fs, k_fit, model)
    if model is not None:
        _draw_model(model, members, axes, log, fs, ref)
    title = _title(members)
    if fit is not None:
        title += _draw_fit(fit, fit_tf, members[k_fit], axes, log, fs, ref)
    return _finish(fig, axes, log, title)


def _measurements(plant) -> tuple:
    """The plant's measurements (:func:`synth.measured.family.measurements_of`); refuse none."""
    members = measurements_of(plant)
    if not members:
        raise ValueError("plant: expected a plant with a measurement (a MeasuredResponse, a "
                         "MeasuredFamily or a model with [plant.measured]), got "
                         f"{type(plant).__name__} without one")
    return members


def _refuse_for_mimo(first, fit, model):
    """Refuse a fit or a model for MIMO data (drawn for SISO data only)."""
    for what, given in (("fit", fit), ("model", model)):
        if given is not None:
            raise ValueError(f"{what}: drawn for SISO data only, got a "
                             f"{first.shape[0]}x{first.shape[1]} measurement")


def _checked_models(fit, model, fs, source, members):
    """The fit's model and fitted member index (``None`` without a fit); check the model."""
    fit_tf, k_fit = None, None
    if fit is not None:
        fit_tf = model_of_fit(fit)
        _check_rate("fit", fit_tf.fs_hz, fs, source)
        k_fit = _fitted_index(fit, members)
    if model is not None:
        if not hasattr(model, "frequency_response"):
            raise ValueError(f"model: expected a DiscreteTF or ContinuousTF, got "
                             f"{type(model).__name__}")
        _check_rate("model", getattr(model, "fs_hz", None), fs, source)
    return fit_tf, k_fit


def _siso_axes(compare, figsize):
    """The figure and its axes ``(magnitude, phase, error or None)``."""
    fig, axes, _ = task_figure(3 if compare else 2, 1, certificate=False, figsize=figsize,
                               constrained_layout=True)
    ax_mag, ax_ph = axes[0, 0], axes[1, 0]
    ax_err = axes[2, 0] if compare else None
    return fig, (ax_mag, ax_ph, ax_err)


def _draw_members(members, axes, log, fs, k_fit, model):
    """Each member's lines and discs (and the model's error against it); the first's phase."""
    ax_mag, ax_ph, ax_err = axes
    colors = [f"C{k % 10}" for k in range(len(members))]
    ref_f, ref_ph = None, None   # the first member's phase: the models start near it
    shaded = False               # the discs are labelled once
    for k, m in enumerate(members):
        f, H, r = m.frequency_hz, m.H, m.radius
        keep = f > 0 if log else np.ones(f.size, bool)
        f, H = f[keep], H[keep]
        fitted = k_fit is not None and k == k_fit
        label = _name(m) + (" (fitted)" if fitted else "")
        lw = 1.8 if fitted else 1.0
        ph = _phase_deg(H)
        if ref_f is None:
            ref_f, ref_ph = f, ph
        ax_mag.plot(f, _db(H), color=colors[k], lw=lw, label=label, gid=f"member{k}")
        ax_ph.plot(f, ph, color=colors[k], lw=lw, label=label, gid=f"member{k}")
        if r is not None:
            _draw_discs(ax_mag, ax_ph, f, H, ph, r[keep], colors[k], k, labelled=not shaded)
            shaded = True
        if model is not None:
            G = model.frequency_response(_omega(f, fs))
            ax_err.plot(f, np.abs(G - H) / np.abs(H), color=colors[k], ls="--", lw=0.8,
                        label=f"model vs {_name(m)}", gid=f"model_error{k}")
    return ref_f, ref_ph


def _draw_discs(ax_mag, ax_ph, f, H, ph, r, color, k, *, labelled):
    """Shade member ``k``'s discs ``|H| +- r`` in magnitude and the phase they span."""
    mag = np.abs(H)
    floor = np.min(mag) * 10 ** (-_FLOOR_DB / 20)
    ax_mag.fill_between(f, _db(np.maximum(mag - r, floor)), _db(mag + r),
                        color=color, alpha=0.2, lw=0, gid=f"radius{k}",
                        label="|H| +- radius" if labelled else None)
    half = np.where(r < mag, np.degrees(np.arcsin(np.minimum(r / mag, 1.0))), 180.0)
    ax_ph.fill_between(f, ph - half, ph + half, color=color, alpha=0.2, lw=0,
                       gid=f"radius{k}")


def _start_phase(fa, G, ref):
    """The unwrapped phase of ``G`` on ``fa``, started near the first member's phase."""
    ref_f, ref_ph = ref
    return _phase_deg(G, ref=float(np.interp(fa[0], ref_f, ref_ph)))


def _draw_model(model, members, axes, log, fs, ref):
    """The model's magnitude and phase lines over the measured band."""
    ax_mag, ax_ph, _ = axes
    lo_all = min(float(m.frequency_hz[m.frequency_hz > 0][0] if log else m.frequency_hz[0])
                 for m in members)
    hi_all = max(float(m.frequency_hz[-1]) for m in members)
    fm = _grid(lo_all, hi_all, log)
    G = model.frequency_response(_omega(fm, fs))
    ax_mag.plot(fm, _db(G), color="k", ls="--", lw=1.0, label="model", gid="model")
    ax_ph.plot(fm, _start_phase(fm, G, ref), color="k", ls="--", lw=1.0, label="model",
               gid="model")


def _title(members) -> str:
    """The title: the one member's file name, or the family's size."""
    return (f"measured: {_name(members[0])}" if len(members) == 1
            else f"measured: a family of {len(members)}")


def _draw_fit(fit, fit_tf, m, axes, log, fs, ref) -> str:
    """The fit's lines over its band (shaded) and its error; the title's words on the fit."""
    ax_mag, ax_ph, ax_err = axes
    lo, hi = (float(v) for v in fit["band_hz"])
    fb = _grid(max(lo, m.frequency_hz[m.frequency_hz > 0][0]) if log else lo, hi, log)
    G = fit_tf.frequency_response(_omega(fb, fs))
    desc = f"fit: order {fit.get('order')}, delay {fit.get('delay')}"
    ax_mag.plot(fb, _db(G), color="k", lw=1.2, label=desc, gid="fit")
    ax_ph.plot(fb, _start_phase(fb, G, ref), color="k", lw=1.2, label=desc, gid="fit")
    for ax in (ax_mag, ax_ph, ax_err):
        ax.axvspan(lo if lo > 0 or not log else fb[0], hi, color="0.5", alpha=0.08,
                   lw=0, label=f"fit band {lo:g}..{hi:g} Hz" if ax is ax_mag else None,
                   gid="fit_band")
    _draw_fit_error(fit, fit_tf, m, ax_err, lo, hi, log)
    err = fit.get("fit_error") or {}
    if err.get("max") is not None:
        return f"; {desc}, max relative error {err['max']:.3g}"
    return ""


def _draw_fit_error(fit, fit_tf, m, ax_err, lo, hi, log):
    """The fit's relative error against its member over the band, and the tolerance."""
    inb = (m.frequency_hz >= lo) & (m.frequency_hz <= hi)
    if log:
        inb &= m.frequency_hz > 0
    fe, He = m.frequency_hz[inb], m.H[inb]
    Ge = fit_tf.frequency_response(m.omega[inb])
    ax_err.plot(fe, np.abs(Ge - He) / np.abs(He), color="k", lw=1.2, marker=".", ms=2,
                label=f"fit vs {_name(m)}", gid="fit_error")
    if fit.get("tol") is not None:
        ax_err.axhline(float(fit["tol"]), color="0.4", ls=":", lw=0.8,
                       label=f"tol {float(fit['tol']):g}")


def _finish(fig, axes, log, title):
    """Scales, labels, the title, legends and grids; return the figure."""
    ax_mag, ax_ph, ax_err = axes
    scale = "log" if log else "linear"
    ax_mag.set(ylabel="|H| (dB)", xscale=scale, title=title)
    ax_ph.set(ylabel="phase (deg)", xscale=scale)
    last = ax_ph
    if ax_err is not None:
        positive = any(np.any(np.asarray(ln.get_ydata()) > 0) for ln in ax_err.lines)
        ax_err.set(ylabel="|G - H| / |H|", xscale=scale,   # log unless every error is 0
                   yscale="log" if positive else "linear")
        ax_err.legend(fontsize=7)
        last = ax_err
    last.set(xlabel="frequency (Hz)")
    ax_mag.legend(fontsize=7)
    for ax in fig.axes:
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
    return fig


def _plot_mimo(members, log, figsize):
    """One magnitude panel per element of MIMO data (the members' lines and discs)."""
    n_out, n_in = members[0].shape
    fig, axes, _ = task_figure(n_out, n_in, certificate=False, figsize=figsize,
                               constrained_layout=True)
    for i in range(n_out):
        for j in range(n_in):
            ax = axes[i, j]
            for k, m in enumerate(members):
                f = m.frequency_hz
                keep = f > 0 if log else np.ones(f.size, bool)
                h = np.abs(m.H[keep, i, j])
                ax.plot(f[keep], _db(h), color=f"C{k % 10}", lw=1.0, label=_name(m),
                        gid=f"member{k}")
                if m.radius is not None:
                    r = m.radius[keep]
                    floor = np.min(h) * 10 ** (-_FLOOR_DB / 20)
                    ax.fill_between(f[keep], _db(np.maximum(h - r, floor)), _db(h + r),
                                    color=f"C{k % 10}", alpha=0.2, lw=0, gid=f"radius{k}")
            ax.set(title=f"output {i + 1}, input {j + 1}", xscale="log" if log else "linear",
                   ylabel="|H| (dB)" if j == 0 else None,
                   xlabel="frequency (Hz)" if i == n_out - 1 else None)
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
    axes[0, 0].legend(fontsize=7)
    return fig
