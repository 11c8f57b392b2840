from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="pip install nbformat nbclient ipykernel")
nbclient = pytest.importorskip("nbclient", reason="pip install nbclient ipykernel")
pytest.importorskip("matplotlib", reason="pip install matplotlib (the bench extra)")

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "notebooks" / "quickstart.ipynb"


def test_quickstart_uses_only_the_public_api() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    imports = re.findall(r"^\s*(?:from|import)\s+(harvest_plan[\w.]*)", code, re.M)
    assert imports and set(imports) == {"harvest_plan"}, imports


def test_quickstart_runs_top_to_bottom() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # Run from the repository root, as a user of a source checkout would.
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "solutions; max pose error" in text
    # The problem is one where the straight line collides, and both planners solve it.
    assert "straight line collides:" in text
    assert re.search(r"TRRT +EXACT_SOLUTION validated=True waypoints=(\d+)", text)
    assert re.search(r"RRTConnect +EXACT_SOLUTION validated=True", text)
    n_wp = int(re.search(r"TRRT +EXACT_SOLUTION validated=True waypoints=(\d+)", text).group(1))
    assert n_wp > 2, "T-RRT's path is a straight line: pick a problem that needs a detour"
    # The preview is inline (an iframe's srcdoc), not a file.
    html = [
        o["data"]["text/html"]
        for o in outputs
        if o.get("output_type") == "display_data" and "text/html" in o.get("data", {})
    ]
    assert any(
        h.lstrip().startswith("<iframe") and 'srcdoc="' in h and "MeshCat.Viewer" in h for h in html
    )
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the clearance plot
    json.dumps(nb)  # the executed notebook stays serialisable
