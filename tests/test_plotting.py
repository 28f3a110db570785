"""Invariants of the shared figure helpers (synth/plotting.py)."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from synth.plotting import (
    NOT_EVALUATED,
    certificate_panel,
    mark_harmonics,
    mark_not_evaluated,
    task_figure,
)
from synth.result import Certificate, Check


def _cert():
    return Certificate([
        Check("small_gain", 0.8, 1.0, 1250.0, 800),
        Check("rolloff", 1.3, 1.0, 20e3, 400),
        Check("poles", 0.99, 1.0, None, 12),
    ])


def test_harmonics_marked_at_multiples_of_scan():
    fig, ax = plt.subplots()
    f = mark_harmonics(ax, 1100.0, 50e3, 30)
    # invariant: k * scan_hz for k = 1.. while below Nyquist (22 of 30 below 25 kHz)
    np.testing.assert_allclose(f, 1100.0 * np.arange(1, 23))
    xs = [ln.get_xdata()[0] for ln in ax.lines]
    np.testing.assert_allclose(xs, f)
    plt.close(fig)


def test_harmonics_in_axis_units_and_bad_scan():
    fig, ax = plt.subplots()
    mark_harmonics(ax, 500.0, 50e3, 3, unit_hz=1e3)
    np.testing.assert_allclose([ln.get_xdata()[0] for ln in ax.lines], [0.5, 1.0, 1.5])
    with pytest.raises(ValueError, match="scan_hz"):
        mark_harmonics(ax, 0.0, 50e3, 3)
    plt.close(fig)


def test_certificate_panel_one_entry_per_check():
    fig, ax = plt.subplots()
    labels = certificate_panel(ax, SimpleNamespace(certificate=_cert()))
    assert len(labels) == 3 and len(ax.patches) == 3
    assert [t.get_text() for t in ax.get_yticklabels()] == labels
    assert labels[0] == "small_gain @ 1250 Hz: 0.8 <= 1"
    # the failed check (1.3 > 1) is red, the passing ones green
    reds = [p for p in ax.patches if p.get_facecolor()[0] > 0.7 and p.get_facecolor()[1] < 0.3]
    assert len(reds) == 1 and reds[0].get_width() == pytest.approx(1.3)
    plt.close(fig)


def test_certificate_panel_caps_and_says_how_many_left_out():
    checks = [Check(f"c{i}", i / 100, 1.0, 10.0 * i, 5) for i in range(50)]
    fig, ax = plt.subplots()
    labels = certificate_panel(ax, SimpleNamespace(certificate=Certificate(checks)),
                               max_checks=10)
    assert len(labels) == 10 and "40 more" in ax.get_title()
    # the drawn ones are the smallest margins (largest values)
    assert all(lab.startswith(f"c{i}") for lab, i in zip(labels, range(40, 50), strict=True))
    plt.close(fig)


def test_empty_certificate_and_not_evaluated_text():
    fig, (a, b) = plt.subplots(1, 2)
    assert certificate_panel(a, SimpleNamespace(certificate=Certificate())) == []
    mark_not_evaluated(b)
    texts = [t.get_text() for ax in (a, b) for t in ax.texts]
    assert texts == ["no certificate checks", NOT_EVALUATED]
    plt.close(fig)


def test_task_figure_adds_certificate_row_last():
    fig, axes, cax = task_figure(2, 3, certificate=True)
    assert isinstance(fig, Figure) and axes.shape == (2, 3) and len(fig.axes) == 7
    assert fig.axes[-1] is cax
    plt.close(fig)
    fig, axes, cax = task_figure(2, 2, certificate=False)
    assert cax is None and len(fig.axes) == 4
    plt.close(fig)


def certificate_axes(fig):
    """The certificate panel of a task figure (found by its title)."""
    (cax,) = [ax for ax in fig.axes if ax.get_title().startswith("certificate checks")]
    return cax


def _figure_texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts] + [
        t.get_text() for t in fig.texts]


def test_continuous_rc_plot_not_evaluated_says_so():
    # A real task figure: a design with evaluate=False carries the notice, the certificate
    # panel has one bar per check.
    import synth

    d = synth.synthesize("problems/continuous_rc.toml", evaluate=False)
    fig = d.plot()
    assert isinstance(fig, Figure)
    assert NOT_EVALUATED in _figure_texts(fig)
    n = len(d.certificate.checks)
    cax = certificate_axes(fig)
    assert len(cax.patches) == n and len(cax.get_yticklabels()) == n
    plt.close(fig)


def test_vfd_plot_harmonics_certificate_row_and_notice():
    # The certificate row of vfd (on by default): one bar per check; the
    # sensitivity panel marks k * 1100 Hz; the Table II panel of a non-evaluated design says so.
    import synth

    d = synth.synthesize("problems/fractional_rc.toml", evaluate=False)
    fig = d.plot(certificate=True, harmonics=5)
    assert len(fig.axes) == 5 and fig.axes[4] is certificate_axes(fig)
    assert len(fig.axes[4].patches) == len(d.certificate.checks)
    marks = [ln.get_xdata()[0] for ln in fig.axes[2].lines if ln.get_linestyle() == ":"]
    np.testing.assert_allclose(marks, 1100.0 * np.arange(1, 6))
    assert [t.get_text() for t in fig.axes[3].texts] == [NOT_EVALUATED]
    plt.close(fig)


def test_labels_leave_out_the_where_record():
    """A measured check's ``where`` (band, gap, member file) stays out of its label: name,
    worst frequency, value and bound only."""
    c = Check("small_gain_measured", 0.5, 1.0, 1000.0, 200,
              where={"measured_band_lo_hz": 0.0, "member": "data/a_very_long_file_name.csv"})
    fig, ax = plt.subplots()
    labels = certificate_panel(ax, SimpleNamespace(certificate=Certificate([c])))
    assert labels == ["small_gain_measured @ 1000 Hz: 0.5 <= 1"]
    plt.close(fig)


def test_not_evaluated_says_why():
    """evaluate=False, a design that did not succeed, a problem without [evaluation]."""
    from synth.plotting import NOT_EVALUATED, not_evaluated_text

    def d(evaluated, status, raw):
        return SimpleNamespace(evaluated=evaluated, status=status,
                               success=status == "optimal", problem=SimpleNamespace(raw=raw))

    assert not_evaluated_text(d(False, "optimal", {"evaluation": {}})) == NOT_EVALUATED
    assert not_evaluated_text(d(True, "infeasible", {})) == \
        "not evaluated: the design is infeasible"
    assert not_evaluated_text(d(True, "optimal", {"task": "vfd"})) == \
        "not evaluated: the problem file has no [evaluation]"
    fig, ax = plt.subplots()
    assert "no [evaluation]" in mark_not_evaluated(
        ax, design=d(True, "optimal", {})).get_text()
    plt.close(fig)
