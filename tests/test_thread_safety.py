"""Shared state of a process used by several threads at once (a Dask worker of N threads).

* ``synth.filters.fir_inverse._qr``'s factorisation cache: looked up, refreshed and evicted
  from many threads, with a byte limit small enough that every insertion evicts -- no
  ``KeyError`` and every factorisation is the serial one.
* a task package outside synth (``SYNTH_TASK_PATH``) imported by one thread while another
  asks for the same task: the second waits for the import and gets the same instance, not
  the half-initialised module (which holds no Task subclass yet: an ImportError before).

The compiled-problem cache is held per thread (tests/test_problem_cache.py).
"""

from __future__ import annotations

import sys
import textwrap
import threading
import types

import numpy as np
import pytest

from synth.filters import fir_inverse
from synth.tasks import TASK_PATH_VARIABLE, get_task


@pytest.fixture
def fast_switching():
    """Thread switches every microsecond (CPython's default is 5 ms): races show at once."""
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    yield
    sys.setswitchinterval(old)


def test_qr_cache_from_many_threads(monkeypatch, fast_switching):
    monkeypatch.setattr(fir_inverse, "_QR_CACHE", {})
    monkeypatch.setattr(fir_inverse, "_QR_CACHE_BYTES", 1.0)   # every insertion evicts
    omega = np.linspace(0.01, np.pi, 40)
    weight = np.ones(omega.size)
    sizes = (3, 4, 5)
    serial = {p: fir_inverse._qr(omega, p, weight, 0.0) for p in sizes}
    errors, done = [], []

    def work(k):
        try:
            for i in range(200):
                p = sizes[(i + k) % len(sizes)]
                qr, tau, r = fir_inverse._qr(omega, p, weight, 0.0)
                np.testing.assert_array_equal(r, serial[p][2])
            done.append(k)
        except Exception as exc:  # noqa: BLE001 -- reported by the assertion below
            errors.append(repr(exc))

    threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and sorted(done) == list(range(6))
    assert len(fir_inverse._QR_CACHE) == 1   # the byte limit held


#: A task package whose import waits, half done, until the test releases it.
GATED = textwrap.dedent('''
    import sys
    gate = sys.modules["synth_test_import_gate"]
    gate.entered.set()
    gate.release.wait(30)

    from synth.tasks.contract import Task


    class Gated(Task):
        NAME = "gated_import"

        def parse_spec(self, reader):
            return {}

        def setup(self, spec):
            return {}

        def design(self, setup, *, method, solver, solver_options):
            return None

        def certificate(self, setup, values):
            return None

        def plot(self, design, **kwargs):
            return None

        def export_tables(self, setup, values):
            return {}, {}
''')


def test_external_task_imported_by_one_thread_is_waited_for_by_another(tmp_path,
                                                                       monkeypatch):
    (tmp_path / "gated_import").mkdir()
    (tmp_path / "gated_import" / "__init__.py").write_text(GATED)
    gate = types.SimpleNamespace(entered=threading.Event(), release=threading.Event())
    monkeypatch.setitem(sys.modules, "synth_test_import_gate", gate)
    monkeypatch.setenv(TASK_PATH_VARIABLE, str(tmp_path))
    monkeypatch.delitem(sys.modules, "synth_task_gated_import", raising=False)
    got: dict = {}

    def ask(who):
        try:
            got[who] = get_task("gated_import")
        except Exception as exc:  # noqa: BLE001 -- reported by the assertion below
            got[who] = repr(exc)

    first = threading.Thread(target=ask, args=("first",))
    first.start()
    assert gate.entered.wait(30)          # the first thread is inside the import
    second = threading.Thread(target=ask, args=("second",))
    second.start()
    second.join(0.5)
    assert second.is_alive()              # waiting for the import, not taking the half module
    gate.release.set()
    first.join(30)
    second.join(30)
    assert type(got["first"]).__name__ == "Gated", got
    assert got["second"] is got["first"]
    sys.modules.pop("synth_task_gated_import", None)
