"""The notebooks run top to bottom on small settings (BIGFOOT_NOTEBOOK_QUICK=1).

Each notebook's code cells are executed in order in one namespace of a fresh interpreter with
matplotlib's Agg backend, the way a kernel would run them (no Jupyter needed for the test).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))

RUNNER = """
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
nb = json.load(open(sys.argv[1]))
ns = {"__name__": "__main__"}
for i, cell in enumerate(nb["cells"]):
    if cell["cell_type"] != "code":
        continue
    src = "".join(cell["source"])
    exec(compile(src, f"{sys.argv[1]}:cell{i}", "exec"), ns)
    plt.close("all")
print("ran", sum(c["cell_type"] == "code" for c in nb["cells"]), "code cells")
"""


def test_there_are_notebooks():
    names = {p.stem for p in NOTEBOOKS}
    assert {"model_tour", "paper_reproduction"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path):
    nb = json.loads(path.read_text())
    assert nb["nbformat"] == 4
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [], "commit notebooks without outputs"
    env = {**os.environ, "BIGFOOT_NOTEBOOK_QUICK": "1", "MPLBACKEND": "Agg"}
    r = subprocess.run(
        [sys.executable, "-c", RUNNER, str(path)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        env=env,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "code cells" in r.stdout
