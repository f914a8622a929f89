"""Notebooks run top to bottom against the committed archives."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NB = Path(__file__).parent.parent / "notebooks"


#: fab-and-reset simulates reset pulses (~45 s on a 2-core CI machine): in the slow tier, which CI runs too
@pytest.mark.parametrize("name", ["pareto-front", "thesis-figures", "resume-and-compare", "latch-criterion",
                                  pytest.param("fab-and-reset", marks=pytest.mark.slow)])
def test_notebook_executes(name, tmp_path):
    book = nbformat.read(NB / f"{name}.ipynb", as_version=4)
    NotebookClient(book, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NB)}}).execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
