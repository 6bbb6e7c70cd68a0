"""The model contract is complete: what the library needs to know about a model
or a ship comes through the contract's hooks (jaxship.models) and the ship
files (jaxship/ships/), never from comparing names.

* a source scan (ast, not a regex over text, so comments and docstrings do not
  count) of jaxship/ and identification/ outside jaxship/models/ and
  jaxship/ships/ for branches on a model or ship name: a comparison (==, !=,
  in, match/case) with a string that is a registered model name, a built-in
  ship name or a ship family (the part before the first "-": "sr108",
  "kvlcc2"); a table keyed by such a name; a `.startswith` / `.endswith`
  with such a name, or of one name against another (a ship-name prefix rule). Comparing two ships' names with each other
  (is this log's ship the fitted one?) names no ship and is allowed. The scan
  is checked on the code it replaced (the old environment/loads.py and
  environment/shipdata.py, inlined below): it must find their branches;
* the hooks: every registered model passes check_contract, takes the shared
  actuator sections, and the accessors give the documented defaults;
* the windage table: every key of jaxship.environment.ShipData is a key of the
  loader's [windage] table, and every built-in ship has one.
"""

from __future__ import annotations

import ast
import types
from pathlib import Path

import numpy as np
import pytest

import jaxship
from jaxship import actuators, models, ships
from jaxship.environment import ShipData, for_ship, loads

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("jaxship", "identification")
EXEMPT = ("jaxship/models/", "jaxship/ships/")   # where model and ship knowledge belongs


def _names():
    """Every string that names a model or a ship."""
    ship_names = set(ships.builtin_ships())
    return set(models.MODELS) | ship_names | {n.split("-")[0] for n in ship_names}


def _strings(node):
    """The string constants a node is, or holds as a tuple/list/set display."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [s for e in node.elts for s in _strings(e)]
    return []


def _mentions_name(node) -> bool:
    """An expression that reads a name: `name`, `ship.name`, `model.NAME`, `meta["name"]`."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name) and "name" in sub.id.lower():
            return True
        if isinstance(sub, ast.Attribute) and "name" in sub.attr.lower():
            return True
        if isinstance(sub, ast.Constant) and sub.value == "name":
            return True
    return False


def name_branches(source: str, names) -> list[tuple[int, str]]:
    """(line, what) for each branch on a model or ship name in Python source."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            for operand in (node.left, *node.comparators):
                hits = [s for s in _strings(operand) if s in names]
                if hits:
                    found.append((node.lineno, f"comparison with {hits}"))
        elif isinstance(node, ast.MatchValue):
            hits = [s for s in _strings(node.value) if s in names]
            if hits:
                found.append((node.lineno, f"case {hits}"))
        elif isinstance(node, ast.Dict):
            hits = [s for k in node.keys if k is not None for s in _strings(k) if s in names]
            if hits:
                found.append((node.lineno, f"a table keyed by {hits}"))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr in ("startswith", "endswith")):
            # a ship-name prefix rule: a name tested against a model/ship name or against another name
            # (not a file suffix or a unit: ".csv", "_deg")
            literal = [s for a in node.args for s in _strings(a) if s in names]
            if literal or (_mentions_name(node.func.value) and any(_mentions_name(a) for a in node.args)):
                found.append((node.lineno, f".{node.func.attr} on a name"))
    return found


def _sources():
    for top in SCANNED:
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if not rel.startswith(EXEMPT):
                yield rel, path.read_text(encoding="utf-8")


def test_no_branch_on_a_model_or_ship_name_outside_the_models_and_ship_files():
    names = _names()
    found = [f"{rel}:{line}: {what}" for rel, text in _sources() for line, what in name_branches(text, names)]
    assert not found, ("model or ship knowledge by name outside jaxship/models/ and jaxship/ships/ (declare a "
                       "hook in jaxship.models or put the data in the ship file):\n" + "\n".join(found))


# The branches this issue removed, as they were (environment/loads.py and environment/shipdata.py).
OLD_LOADS = '''
def inverse_mass_si(ship):
    P = ship.params
    name = ship.model.NAME
    if name == "son_nomoto":
        from jaxship.models.son_nomoto import mass_matrix
        M = mass_matrix(P)
    elif name == "blanke_jensen":
        M = mass_matrix(P, jnp.zeros_like(P["m"]))
    elif name == "mmg":
        return _mmg_inverse_mass(P)
'''
OLD_SHIPDATA = '''
DEFAULTS = {
    "sr108": dict(L_oa=183.0, B=25.4),
    "kvlcc2": dict(L_oa=333.0, B=58.0),
}

def for_ship(ship):
    name = getattr(ship, "name", "") or ""
    for family, values in DEFAULTS.items():
        if name.startswith(family):
            return _data(**values)
'''


def test_the_scan_finds_the_old_branches():
    names = _names()
    old_loads = name_branches(OLD_LOADS, names)
    assert [line for line, _ in old_loads] == [5, 8, 10]          # the three model-name branches
    old_shipdata = name_branches(OLD_SHIPDATA, names)
    assert [what for _, what in old_shipdata] == ["a table keyed by ['sr108', 'kvlcc2']"]
    # a family rule with the names written in, or matched name against name
    assert [w for _, w in name_branches("ok = ship.name.startswith('kvlcc2')\n"
                                        "same = name.startswith(named + '-')\n", names)] == [
        ".startswith on a name", ".startswith on a name"]
    # and it names no ship where none is named: a comparison of two ships' names, a literal elsewhere
    assert name_branches("if truth.name != ship.name:\n    pass\nload_ship('sr108')\nx = k.startswith('X_')\n",
                         names) == []


@pytest.mark.parametrize("name", sorted(models.MODELS))
def test_every_model_keeps_the_contract_and_the_shared_sections(name):
    model = models.get(name)
    assert models.check_contract(model) is model
    for section, keys in actuators.SHARED_SECTIONS.items():
        assert model.PARAMETERS[section] == keys
    assert list(model.PARAMETERS)[-2:] == list(actuators.SHARED_SECTIONS)   # ship files keep their order
    assert models.SHARED_SECTIONS is actuators.SHARED_SECTIONS
    hints = models.manoeuvre_hints(model)
    known = {n for t in (model.PARAMETERS, getattr(model, "OPTIONAL", {})) for v in t.values() for n in v}
    assert set(hints) <= known and all(isinstance(v, str) and v for v in hints.values())


def test_a_model_that_copies_the_shared_sections_wrongly_is_refused():
    good = types.SimpleNamespace(NAME="x", PARAMETERS={"hull": ("a",), **actuators.SHARED_SECTIONS},
                                 body_accelerations=None, validate_state=None)
    models.check_contract(good)
    missing = types.SimpleNamespace(**{**vars(good), "PARAMETERS": {"hull": ("a",)}})
    with pytest.raises(TypeError, match=r"shared section \[steering\]"):
        models.check_contract(missing)
    copied = types.SimpleNamespace(**{**vars(good), "PARAMETERS": {
        "hull": ("a",), "steering": ("delta_max", "T_rudder"), "shaft": actuators.SHAFT}})
    with pytest.raises(TypeError, match=r"shared section \[steering\]"):
        models.check_contract(copied)
    with pytest.raises(TypeError, match="MANOEUVRE_HINTS names 'b'"):
        models.check_contract(types.SimpleNamespace(**vars(good), MANOEUVRE_HINTS={"b": "a turn"}))


def test_inverse_mass_hook_and_its_default(sr108):
    """The accessor calls the model's hook; a model without one names itself and the ones that have it."""
    with_hook = sorted(n for n, m in models.MODELS.items() if models.has_mass_matrix(m))
    assert with_hook == sorted(n for n in models.MODELS if n != "linear")
    M = np.asarray(loads.inverse_mass_si(sr108))
    np.testing.assert_allclose(M, np.asarray(sr108.model.inverse_mass_si(sr108.params)), rtol=1e-14, atol=0)
    # the prime conversion against the hand-written one: u_dot = 2 X / (rho L^3 (m' + m_x'))
    P = sr108.params
    expected = 2.0 / (float(P["rho"]) * float(P["L"]) ** 3 * (float(P["m"]) + float(P["m_x"])))
    assert M[0, 0] == pytest.approx(expected, rel=1e-13)
    linear = types.SimpleNamespace(NAME="linear")
    with pytest.raises(ValueError, match=r"hook: blanke_jensen, mmg, son_nomoto\); ship 'a-linear-ship' runs the 'linear' model, which has none"):
        models.inverse_mass_si(linear, {}, "a-linear-ship")


def test_windage_table_matches_shipdata_and_every_builtin_ship_has_one():
    assert set(ships.WINDAGE) == set(ShipData._fields) - {"drift"}
    for name in ships.builtin_ships():
        sd = for_ship(jaxship.load_ship(name))
        assert float(sd.z_fk) == float(sd.T) / 2 and float(sd.r_e) == 0.73


def test_windage_travels_with_the_file_not_the_name(tmp_path, sr108):
    """A renamed copy keeps its windage (no name prefix rule); a file without the table has none."""
    renamed = sr108.to_toml().replace('name = "sr108"', 'name = "my-boxship"')
    (tmp_path / "boxship.toml").write_text(renamed.replace("A_L = 2100.0", "A_L = 1800.0"))
    ship = jaxship.load_ship(tmp_path / "boxship.toml")
    assert ship.name == "my-boxship" and float(for_ship(ship).A_L) == 1800.0
    assert ship.params.keys() == sr108.params.keys()          # windage is meta, not a parameter
    head, rest = sr108.to_toml().split("\n[windage]\n")
    bare = head + rest[rest.index("\n["):]                    # the file without its [windage] table
    (tmp_path / "bare.toml").write_text(bare)
    with pytest.raises(ValueError, match=r"ship 'sr108'.*no \[windage\] table"):
        for_ship(jaxship.load_ship(tmp_path / "bare.toml"))


@pytest.mark.parametrize("edit, message", [
    ("A_L = 2100.0", r"\[windage\] A_L = -1.0 is not physical"),
    ("h_wind = 12.0", r"missing key\(s\) \['h_wind'\] in \[windage\]"),
])
def test_windage_errors_name_the_file_and_key(tmp_path, sr108, edit, message):
    text = sr108.to_toml()
    text = text.replace(edit, "A_L = -1.0" if edit.startswith("A_L") else "")
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(jaxship.errors.ShipFileError, match="bad.toml: .*" + message):
        jaxship.load_ship(tmp_path / "bad.toml")


def test_manoeuvre_hints_reach_the_advice(sr108):
    """A rudder-inflow term that the monomial heuristic cannot read gets its model's advice; a model
    without the hook gets the heuristic alone."""
    from identification.uncertainty import suggest_manoeuvre

    assert "both sides" in suggest_manoeuvre(["gamma_pos"], sr108.model)
    assert "both sides" in suggest_manoeuvre(["gamma_pos"], jaxship.load_ship("kvlcc2-mmg").model)
    assert models.manoeuvre_hints(jaxship.load_ship("sr108-bj").model) == {}
    assert suggest_manoeuvre(["gamma_pos"], None).startswith("a manoeuvre that excites")


def test_windage_is_part_of_the_ships_static_identity(sr108):
    """Ships that differ only in their windage do not share a compiled rollout's static data."""
    import jax

    other = jaxship.ship.Ship(sr108.model, sr108.params, sr108.groups,
                              {**sr108.meta, "windage": {**sr108.meta["windage"], "A_L": 1.0}})
    same = jaxship.ship.Ship(sr108.model, sr108.params, sr108.groups, dict(sr108.meta))
    aux = lambda s: jax.tree_util.tree_flatten(s)[1]
    assert aux(same) == aux(sr108) and aux(other) != aux(sr108)


def test_shared_sections_have_their_ranges_in_one_place():
    assert set(actuators.SHARED_RANGES) == {n for names in actuators.SHARED_SECTIONS.values() for n in names}
    assert all(ships.PHYSICAL[k] == v for k, v in actuators.SHARED_RANGES.items())


def test_same_hull_is_the_one_ship_name_rule():
    """A log's sidecar ship names this ship or a variant of its hull (cli fit warns otherwise)."""
    assert ships.same_hull("kvlcc2", "kvlcc2-mmg") and ships.same_hull("sr108-mss", "sr108")
    assert ships.same_hull("ships/sr108.toml", "sr108")
    assert not ships.same_hull("sr108", "kvlcc2-mmg") and not ships.same_hull("sr10", "sr108")
