"""The notebooks in ``notebooks/`` run top to bottom and are stored without outputs.

Each notebook is executed with nbclient in a kernel of *this* interpreter: a kernelspec
pointing at ``sys.executable`` is installed into a temporary prefix (never into the user's
home) and found through ``JUPYTER_PATH``, so a ``python3`` kernelspec elsewhere on the machine
cannot substitute another Python.  A cell that raises fails the test that names its notebook.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import nbformat
import pytest
from ipykernel.kernelspec import install as install_kernelspec
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
KERNEL_NAME = "synth-test-python"
#: per-cell limit; each notebook runs in well under a minute on a quiet machine
CELL_TIMEOUT_S = 300


@pytest.fixture(scope="session")
def kernel_name(tmp_path_factory):
    """A kernelspec for ``sys.executable`` in a temporary prefix, on ``JUPYTER_PATH``."""
    prefix = tmp_path_factory.mktemp("jupyter-prefix")
    spec_dir = Path(install_kernelspec(kernel_name=KERNEL_NAME, prefix=str(prefix),
                                       display_name="synth tests"))
    argv = json.loads((spec_dir / "kernel.json").read_text())["argv"]
    assert argv[0] == sys.executable, argv
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("JUPYTER_PATH", str(prefix / "share" / "jupyter"))
        yield KERNEL_NAME


def test_notebooks_exist():
    """One notebook per seed task, named after the task."""
    names = {p.stem for p in NOTEBOOKS}
    missing = {"vfd", "mrc_lowpass", "fir_inverse", "continuous_rc"} - names
    assert not missing, f"no notebook for {sorted(missing)} in {NOTEBOOK_DIR}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_stored_without_outputs(path):
    """Outputs are stripped in git: no outputs, ``execution_count`` null, valid nbformat."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, f"{path.name}: no code cells"
    with_outputs = [k for k, c in enumerate(code) if c.outputs or c.execution_count is not None]
    assert not with_outputs, f"{path.name}: code cells {with_outputs} carry outputs"
    source = "\n".join(c.source for c in code)
    assert "synth.synthesize(" in source, f"{path.name}: does not call synth.synthesize()"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, kernel_name):
    """Execute every cell (cwd = notebooks/); any error fails with the cell's traceback."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, kernel_name=kernel_name, timeout=CELL_TIMEOUT_S,
                            resources={"metadata": {"path": str(NOTEBOOK_DIR)}})
    try:
        client.execute()
    except CellExecutionError as exc:
        pytest.fail(f"{path.name}: a cell raised\n{exc}", pytrace=False)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors, f"{path.name}: {errors[0].ename}: {errors[0].evalue}"
