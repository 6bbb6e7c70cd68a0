"""Ship files: name resolution (a built-in name always means the built-in
ship), `extends` relative to the file that names it, clear errors for bad
files, physical validation naming file and key, and an exact dump/load round
trip. Everything here loads TOML only: no rollout, no compilation."""

import math
import os
import tomllib

import numpy as np
import pytest

import jaxship
from jaxship import ships
from jaxship.errors import JaxshipError, ShipFileError


@pytest.fixture(scope="module")
def sr108_text():
    return jaxship.load_ship("sr108").to_toml()


def _write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# --- name resolution -----------------------------------------------------------------------------

def test_builtin_name_beats_a_file_of_that_name_in_the_cwd(tmp_path, monkeypatch, sr108_text):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path / "sr108", sr108_text.replace("A_R = 33.0376", "A_R = 66.0"))
    assert float(jaxship.load_ship("sr108").params["A_R"]) == 33.0376
    assert float(jaxship.load_ship("sr108-mss").params["A_R"]) == 33.0376   # extends the built-in
    assert float(jaxship.load_ship("./sr108").params["A_R"]) == 66.0         # a path when it looks like one


def test_builtin_name_beats_a_folder_of_that_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sr108").mkdir()
    assert jaxship.load_ship("sr108").name == "sr108"
    assert jaxship.load_ship("sr108-mss").name == "sr108-mss"
    with pytest.raises(ShipFileError, match="sr108: is a folder"):
        jaxship.load_ship("./sr108")


def test_existing_file_without_suffix_is_a_path(tmp_path, monkeypatch, sr108_text):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path / "myship", sr108_text.replace('name = "sr108"', 'name = "mine"'))
    assert jaxship.load_ship("myship").name == "mine"
    with pytest.raises(ShipFileError, match=r"unknown ship 'nosuch': not a built-in ship \['kvlcc2-bj'"):
        jaxship.load_ship("nosuch")
    with pytest.raises(ShipFileError, match="nosuch.toml: no such ship file"):
        jaxship.load_ship("nosuch.toml")


def test_relative_extends_resolves_against_the_naming_file(tmp_path, monkeypatch, sr108_text):
    _write(tmp_path / "fleet" / "base.toml", sr108_text.replace("A_R = 33.0376", "A_R = 40.0"))
    _write(tmp_path / "fleet" / "variants" / "a.toml",
           'name = "a"\nextends = "../base.toml"\n[steering]\ndelta_max = 0.25\n')
    _write(tmp_path / "fleet" / "b.toml", 'name = "b"\nextends = "base"\n')      # a bare name of a sibling file
    _write(tmp_path / "elsewhere" / "base.toml", sr108_text.replace("A_R = 33.0376", "A_R = 1.0"))
    monkeypatch.chdir(tmp_path / "elsewhere")    # a decoy base.toml in the cwd must not be used
    a = jaxship.load_ship(tmp_path / "fleet" / "variants" / "a.toml")
    assert float(a.params["A_R"]) == 40.0 and float(a.params["delta_max"]) == 0.25
    assert float(jaxship.load_ship(str(tmp_path / "fleet" / "b.toml")).params["A_R"]) == 40.0


def test_derived_file_may_switch_the_angle_form(tmp_path):
    # sr108 gives delta_max_deg; a file extending it may give delta_max in radians instead
    p = _write(tmp_path / "x.toml", 'extends = "sr108"\n[steering]\ndelta_max = 0.2\n')
    assert float(jaxship.load_ship(p).params["delta_max"]) == 0.2


def test_extends_cycle(tmp_path):
    _write(tmp_path / "a.toml", 'extends = "b.toml"\n')
    _write(tmp_path / "b.toml", 'extends = "a.toml"\n')
    with pytest.raises(ShipFileError, match="cycle"):
        jaxship.load_ship(tmp_path / "a.toml")


# --- malformed files -----------------------------------------------------------------------------

@pytest.mark.parametrize("content, match", [
    (b"extends = 5\n", r"'extends' must be a ship name or a path \(a string\), got int 5"),
    (b'extends = "nope-nope"\n', r"key 'extends': unknown ship 'nope-nope'"),
    (b"\xff\xfe\x00\x01binary", r"not a UTF-8 text file \(byte 0"),
    ('name = "café"\n'.encode("latin-1"), r"not a UTF-8 text file \(byte 11"),
    (b"name = \x00", "NUL byte"),
    (b"[particulars\n", "not valid TOML"),
    (b"model = 3\n", "top-level key 'model' must be a string"),
    (b'model = "son_nomoto"\ninfo = 3\n', "'info' must be a table"),
    (b"", "missing top-level key 'model'"),
])
def test_bad_files_raise_ship_file_error_naming_the_file(tmp_path, content, match):
    p = tmp_path / "bad.toml"
    p.write_bytes(content)
    with pytest.raises(ShipFileError, match=match) as info:
        jaxship.load_ship(p)
    assert str(p) in str(info.value)


# --- physical validation -------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, match", [
    ("A_R = 33.0376", "A_R = -33.0376", r"\[rudder\] A_R = -33.0376 is not physical: the rudder area must be > 0"),
    ("delta_max_deg = 35.0", "delta_max_deg = -35.0", r"\[steering\] delta_max_deg = -35.0 deg"),
    ("delta_max_deg = 35.0", "delta_max_deg = 120.0", r"must be > 0 and <= 1.5708 rad \(90 deg\)"),
    ("delta_dot_max_deg = 5.0", "delta_dot_max_deg = 0.0", r"\[steering\] delta_dot_max_deg"),
    ("m = 0.00792", "m = 0.0", r"\[mass\] m = 0.0 is not physical"),
    ("L = 175.0", "L = 1e+35", r"\[particulars\] L = 1e\+35 is not physical: the length .* <= 2000 m"),
    ("rho = 1025.0", "rho = -1025.0", r"\[particulars\] rho = -1025.0"),
    ("nabla = 21222.0", "nabla = 0.0", r"\[particulars\] nabla"),
    ("D = 6.533", "D = -6.533", r"\[propeller\] D"),
    ("n_max = 160.0", "n_max = -1.0", r"\[shaft\] n_max"),
    ("T_rudder = 1.0", "T_rudder = 0.0", r"\[steering\] T_rudder"),
    ("delta_max_deg = 35.0", "delta_max_deg = 35.0\ndelta_max = 0.6", r"gives both 'delta_max_deg' and 'delta_max'"),
    ("A_R = 33.0376", "A_R = 1e400", r"\[rudder\] A_R is not finite"),
])
def test_physically_invalid_values_are_rejected_naming_the_key(tmp_path, sr108_text, old, new, match):
    assert old in sr108_text
    p = _write(tmp_path / "ship.toml", sr108_text.replace(old, new))
    with pytest.raises(ShipFileError, match=match) as info:
        jaxship.load_ship(p)
    assert str(p) in str(info.value)


def test_every_builtin_ship_is_physical():
    for name in jaxship.builtin_ships():
        ship = jaxship.load_ship(name)     # loading runs the checks
        for key, (lo, hi, inclusive, _, _) in ships.PHYSICAL.items():
            if key in ship.params:
                v = float(ship.params[key])
                assert (v >= lo if inclusive else v > lo) and v <= hi, (name, key, v)


# --- round trip ------------------------------------------------------------------------------------

def test_dump_load_round_trip_is_exact_to_the_last_bit(tmp_path):
    ship = jaxship.load_ship("sr108")
    # values whose degrees do not read back to the same radians (the old 1-ulp loss in delta_dot_max)
    odd = ship.replace(delta_dot_max=0.08774783591014064, delta_max=0.6108652381980154)
    lossy = [v for v in (float(odd.params["delta_dot_max"]), float(odd.params["delta_max"]))
             if math.radians(float(repr(math.degrees(v)))) != v]
    assert lossy, "the test needs a value whose degrees round trip loses a bit"
    rng = np.random.default_rng(0)
    odd = odd.replace(**{k: float(odd.params[k]) * (1 + rng.uniform(-0.1, 0.1))
                         for k in odd.names("hull", "roll")})
    for i, ship_ in enumerate((ship, odd, jaxship.load_ship("kvlcc2-bj"))):
        path = tmp_path / f"{i}.toml"
        ship_.to_toml(path)
        back = jaxship.load_ship(path)
        assert set(back.params) == set(ship_.params)
        for k in ship_.params:
            assert float(back.params[k]) == float(ship_.params[k]), k
    assert sorted(os.listdir(tmp_path)) == ["0.toml", "1.toml", "2.toml"]   # written atomically: no temporaries


def test_dump_escapes_strings(tmp_path):
    ship = jaxship.load_ship("sr108")
    text = ships.dump(ship.model, ship.params, ship.groups, {**ship.meta, "description": 'a "q" \\ \n\t\x7f é'})
    assert tomllib.loads(text)["description"] == 'a "q" \\ \n\t\x7f é'


def test_ship_file_error_is_a_project_error_and_a_value_error():
    assert issubclass(ShipFileError, JaxshipError) and issubclass(ShipFileError, ValueError)
