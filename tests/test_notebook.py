"""docs/fit_your_own_ship.ipynb runs: its code cells are executed in order in
one namespace (no Jupyter kernel), in a temporary folder. It imports a
logger-style export with a map file, fits it and validates on a second log;
the assertions here check what the tutorial claims."""

import json
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "fit_your_own_ship.ipynb"


@pytest.mark.slow
def test_fit_your_own_ship_notebook_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cells = [c for c in json.loads(NOTEBOOK.read_text())["cells"] if c["cell_type"] == "code"]
    ns = {"__name__": "__notebook__"}
    for k, cell in enumerate(cells):
        exec(compile("".join(cell["source"]), f"{NOTEBOOK.name} cell {k + 1}", "exec"), ns)
    rep = ns["report"]
    assert rep["verdict"] in ("adequate", "sigmas_misdeclared"), rep["adequacy"]["message"]
    (init,) = rep["initial_state"]["logs"].values()
    assert init["choice"] == "estimated"
    assert rep["rudder_input"][0]["rudder_input"] == "measured"
    # within 2% of the truth; NOT within 3 se here: the noisy measured rudder,
    # prescribed as the input, biases N_v by ~1% (errors in variables, see Limits)
    for c in rep["coefficients"].values():
        assert abs(c["error_rel"]) < 0.02
    assert rep["prediction"]["validation"][0]["rms_psi_deg"] < 0.5
