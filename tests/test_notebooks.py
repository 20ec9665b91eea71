"""The notebooks run end to end (nbclient, cwd = notebooks/) and are stored without outputs.

Each notebook carries its own assertion cells (a number checked against the paper or the
sample's truth file); an AssertionError there fails this test.
"""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
TIMEOUT_S = 120  # per cell


def test_there_are_notebooks():
    assert [p.name for p in NOTEBOOKS][:3] == [
        "01_paper_case_study.ipynb", "02_analyse_a_sweep_log.ipynb", "03_calibrate_and_redesign.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.execution_count is None, f"{path.name} cell {i}: clear the outputs before committing"
            assert cell.outputs == [], f"{path.name} cell {i}: clear the outputs before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_has_an_assertion_cell(path):
    nb = nbformat.read(path, as_version=4)
    assert any("assert" in c.source for c in nb.cells if c.cell_type == "code")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=TIMEOUT_S, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK_DIR)}})
    client.execute()  # raises CellExecutionError (with the failing cell) on any error
