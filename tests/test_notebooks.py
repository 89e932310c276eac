"""Every notebook in notebooks/ executes without error (nbclient, kernel python3).

Slow (about 30 s to 100 s each): `pytest -m slow` runs them. With ``EFN_DOCS_NOTEBOOKS=DIR``
each executed notebook is also written to DIR, and ``mkdocs build`` renders those copies
instead of executing the notebooks a second time (docs/_hooks.py; CI does this).
"""

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path):
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), (
        "notebooks are committed without outputs"
    )
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    ).execute()
    text = "\n".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs
    )
    # A figure left as a cell's value must render (a bare matplotlib Figure shows only its
    # text repr unless the inline backend is on: `%matplotlib inline` in the first cell).
    for c in nb.cells:
        for o in c.get("outputs", []):
            data = o.get("data", {})
            if data.get("text/plain", "").startswith("<Figure size"):
                assert "image/png" in data, f"{path.name}: a figure without an image"
    if path.stem == "01_paper_reproduction":
        assert "(28) with + (derived)" in text
    folder = os.environ.get("EFN_DOCS_NOTEBOOKS")
    if folder:
        # for the documentation site; written whole, then renamed, so no half-written copy
        target = Path(folder) / path.name
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{target.name}.partial")
        nbformat.write(nb, partial)
        partial.replace(target)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_committed_without_outputs(path):
    # The quick half of the check above, in the default run.
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")
