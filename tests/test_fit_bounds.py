"""Physical bounds in the fit: each model's BOUNDS (jaxship.models.Bound, the
ranges its validate_params asks for) keep the free coefficients inside the
LM active set, and a fit that ends on one says which."""

from pathlib import Path

import numpy as np
import pytest

import jaxship
from jaxship import models

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("ship_name", ["kvlcc2-mmg-fit", "sr108-bj"])
def test_declared_bounds_are_the_ranges_validate_params_checks(ship_name):
    # catches: a BOUNDS entry that disagrees with validate_params (a fit held inside a box that still
    # makes an invalid ship, or kept out of values the model accepts)
    ship = jaxship.load_ship(ship_name)
    P = {k: float(np.asarray(v)) for k, v in ship.params.items()}
    bounds = models.parameter_bounds(ship.model)
    assert bounds, f"{ship.model.NAME} declares no bounds"
    assert ship.model.validate_params(P) == []
    for name, b in bounds.items():
        for edge, closed, sign in ((b.lo, b.lo_closed, -1.0), (b.hi, b.hi_closed, 1.0)):
            if edge is None:
                continue
            eps = 1e-9 * max(1.0, abs(edge))
            if name == "D_P":      # D_P <= H_R: keep the coupled check out of the way
                P2 = dict(P, H_R=1e9)
            elif name == "swirl_delta":   # a single-screw term: valid at all only with rotation +-1
                P2 = dict(P, rotation=1.0)
            else:
                P2 = dict(P)
            bad = ship.model.validate_params({**P2, name: edge + sign * eps})
            assert any(name in m for m in bad), (name, edge)
            on_edge = ship.model.validate_params({**P2, name: edge})
            assert (not any(name in m for m in on_edge)) == closed, (name, edge, closed)


def test_register_refuses_bounds_on_unknown_parameters():
    # catches: a typo in BOUNDS (the bound would silently never apply)
    import types
    m = types.SimpleNamespace(NAME="x", PARAMETERS={"hull": ("a",)}, body_accelerations=None,
                              validate_state=None, BOUNDS={"b": models.Bound(0.0)})
    with pytest.raises(TypeError, match="'b'"):
        models.check_contract(m)
    m.BOUNDS = {"a": models.Bound(1.0, 0.0)}
    with pytest.raises(TypeError, match="lo < hi"):
        models.check_contract(m)


def test_fit_that_runs_out_of_the_physical_range_ends_on_the_bound_with_a_valid_ship():
    # catches: the failure, kept cheap. kvlcc2-mmg-fit (the wrong ship for the log) fitted to
    # 100 s of the SR108 zigzag 20/20 drives C_1 (> 0) negative in its first steps (the default free
    # set, with rk4, drives zeta_roll below 0: -0.059 after 4 iterations on main), and `jaxship fit --out`
    # then refused to write its own result. Here 8 of the default free set, Euler steps (a quarter of
    # rk4's compilation): the fit holds C_1 on C_1 > 0, ends with a valid ship, and the report line names
    # the bound.
    import identification as idf
    from identification.fit import bound_warnings
    from identification.trials import read_trial
    from identification.trials.inputs import choose_rudder

    ship = jaxship.load_ship("kvlcc2-mmg-fit")
    log = read_trial(ROOT / "datasets" / "sr108" / "zigzag_20_20.csv").subset(t_max=100.0)
    log, _ = choose_rudder(log, "command", ship)
    problem = idf.OutputError(ship, [log], free="zeta_roll,z_H,z_R,C_1,w_P0,t_P,N_r,Y_v", dt=0.5, method="euler")
    res = idf.fit(problem, max_iter=3, progress=False)
    hit = {b["name"]: b for b in res.bounds_hit()}
    assert "C_1" in hit and hit["C_1"]["bound"] == "C_1 > 0" and hit["C_1"]["physical"], hit
    assert 0.0 < res.values["C_1"] < 1e-5
    assert res.ship_problems() == []
    lines = bound_warnings(res.bounds_hit())
    assert any(line.startswith("C_1 ended on its physical bound C_1 > 0") for line in lines)
    ship_out = res.ship()
    assert ship_out.model.validate_params({k: float(v) for k, v in ship_out.params.items()}) == []


def test_a_start_outside_the_physical_range_is_refused_naming_the_bound():
    # catches: a start outside the box silently projected onto it (the fit would start from another ship)
    import identification as idf
    from identification.trials import read_trial
    from jaxship.errors import ParameterError

    ship = jaxship.load_ship("kvlcc2-mmg-fit").replace(C_1=np.float64(-3.0))
    log = read_trial(ROOT / "datasets" / "sr108" / "zigzag_20_20.csv").subset(t_max=20.0)
    problem = idf.OutputError(ship, [log], free="C_1,w_P0", dt=0.5)
    with pytest.raises(ParameterError, match=r"C_1 > 0 \(start -3\)"):
        idf.fit(problem, max_iter=1, progress=False)
