"""Start-up imports: ``import synth.cli`` (every ``synth batch`` worker pays it) loads neither
scipy.signal (~0.8 s) nor python-control (~0.4 s); the functions that need them import them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def test_import_synth_cli_loads_neither_scipy_signal_nor_control():
    code = ("import sys, synth.cli, synth.lti, synth.harness.statespace, synth.measured.identify; "
            "print(sorted(m for m in ('scipy.signal', 'control') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_state_space_of_foreign_objects_still_recognised():
    # as_state_space looks the two packages up instead of importing them: once loaded (their
    # objects cannot exist before), their systems are converted as before
    import control
    from scipy import signal

    from synth.harness.statespace import as_state_space

    s = as_state_space(signal.dlti([1.0], [1.0, -0.5], dt=1.0))
    t = as_state_space(control.tf([1.0], [1.0, -0.5], 1.0))
    for ss in (s, t):   # 1/(z - 0.5): one state, the pole 0.5
        assert ss.shape == (1, 1, 1)
        assert abs(float(ss.A[0, 0]) - 0.5) < 1e-15
        dc = (ss.C @ np.linalg.solve(np.eye(1) - ss.A, ss.B) + ss.D).item()
        assert abs(dc - 2.0) < 1e-12     # 1 / (1 - 0.5)
