"""``examples/walkthrough.ipynb`` executes from top to bottom (nbclient) and shows what it says."""

from __future__ import annotations

import base64
from pathlib import Path

import nbclient  # the test extra installs nbclient, nbformat and ipykernel
import nbformat

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "walkthrough.ipynb"


def _text(cell) -> str:
    return "".join(o.get("text", "") for o in cell.get("outputs", [])
                   if o.get("output_type") == "stream")


def test_walkthrough_notebook_runs(tmp_path, monkeypatch):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "commit the notebook without outputs"
    monkeypatch.setenv("COLLISIO_NOTEBOOK_OUT", str(tmp_path / "out"))
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    text = "\n".join(_text(c) for c in code)
    assert "1501 frames, steps 119000..120500 every 1, positions with 15" in text
    assert "1501 frames extracted, 0 already stored" in text
    assert "dt               1e-05      sidecar" in text
    assert "window D x 1.0 D:" in text and "whole-silo frames" in text
    # figures: inline PNGs in the outputs, and the file the notebook saves
    pngs = [o["data"]["image/png"] for c in code for o in c.get("outputs", [])
            if "image/png" in o.get("data", {})]
    assert len(pngs) >= 2 and all(len(base64.b64decode(p)) > 5000 for p in pngs)
    assert (tmp_path / "out" / "walkthrough.png").stat().st_size > 5000
    assert (tmp_path / "out" / "observables.nc").is_file()
