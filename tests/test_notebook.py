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
    # the logger logs the measured rudder only: "auto" rebuilds it as the steering machine's response to
    # inferred command steps (the measured rudder prescribed as it is biased N_v by 4.6 se: errors in variables)
    assert rep["rudder_input"][0]["rudder_input"] == "rebuilt"
    assert rep["switch_times"] and all(r["se_s"] < 0.05 for rows in rep["switch_times"].values() for r in rows)
    for c in rep["coefficients"].values():
        assert abs(c["error_rel"]) < 0.02 and abs(c["estimate"] - c["true"]) < 3 * c["se"]
    assert rep["prediction"]["validation"][0]["rms_psi_deg"] < 0.5
