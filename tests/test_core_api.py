"""The functional API: pytrees, jit, vmap, grad, controllers, ship files and errors."""

import functools
import math
import re
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import kinematics, rigid_body


def loss_fn(ship, steps=300, checkpoint=False):
    x0 = ship.initial_state(u=8.0, n=80.0)
    ctrl = jaxship.Control(math.radians(10.0), 80.0)

    def loss(params):
        # the readable backend (the fast one's gradients answer to it in test_backends.py)
        traj = jaxship.simulate(ship.replace(params=params), x0, ctrl, dt=0.2, steps=steps, checkpoint=checkpoint,
                                backend="readable")
        return jnp.mean(traj.psi**2) + jnp.mean(traj.phi**2) * 10 + jnp.mean(traj.u) * 1e-3

    return loss


@functools.lru_cache(maxsize=None)
def trajectory_gradient(checkpoint):
    """One reverse-mode gradient of the loss, shared by the tests below (compiling it is the cost)."""
    ship = jaxship.load_ship("sr108-mss")
    return jax.jit(jax.grad(loss_fn(ship, checkpoint=checkpoint)))(ship.params)


def test_initial_state_names_and_defaults(sr108_mss):
    x = sr108_mss.initial_state(u=8.0, n=80.0)
    assert isinstance(x, jaxship.State)
    assert float(x.u) == 8.0 and float(x.n) == 80.0
    assert all(float(getattr(x, f)) == 0.0 for f in jaxship.STATE_FIELDS if f not in ("u", "n"))
    xdot = sr108_mss.derivatives(x, jaxship.Control(0.0, 80.0))
    assert isinstance(xdot, jaxship.State)
    assert float(xdot.x) == pytest.approx(8.0)  # heading north: x_dot = u


@pytest.mark.slow
def test_jit_equals_eager(sr108_mss):
    x0 = sr108_mss.initial_state(u=8.0, n=80.0)
    ctrl = jaxship.Control(jnp.deg2rad(jnp.linspace(0, 10, 200)), jnp.full(200, 80.0))
    eager = jaxship.simulate(sr108_mss, x0, ctrl, dt=0.1, steps=200)
    jitted = jax.jit(lambda s, x, c: jaxship.simulate(s, x, c, dt=0.1, steps=200))(sr108_mss, x0, ctrl)
    for a, b in zip(jax.tree.leaves(eager), jax.tree.leaves(jitted)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)


@pytest.mark.slow
def test_vmap_equals_loop_over_rudder_and_params(sr108_mss):
    rudders = jnp.deg2rad(jnp.array([-10.0, -3.0, 4.0, 9.0]))
    gains = jnp.array([0.8, 1.0, 1.1, 1.3])
    x0 = sr108_mss.initial_state(u=8.0, n=80.0)

    def run(rudder, gain):
        ship = sr108_mss.replace(N_r=sr108_mss.params["N_r"] * gain)
        return jaxship.simulate(ship, x0, jaxship.Control(rudder, 80.0), dt=0.2, steps=300)

    batched = jax.vmap(run)(rudders, gains)
    assert batched.psi.shape == (4, 301)
    for i in range(4):
        single = run(rudders[i], gains[i])
        np.testing.assert_allclose(batched.psi[i], single.psi, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batched.phi[i], single.phi, rtol=1e-12, atol=1e-14)


@pytest.mark.slow
def test_vmap_over_a_batch_of_ships(sr108_mss):
    ships = jax.tree.map(lambda a: jnp.stack([a, a]), sr108_mss)
    ships = ships.replace(Y_v=jnp.array([-0.0116, -0.0130]))
    x0 = sr108_mss.initial_state(u=8.0, n=80.0)
    run = lambda s: jaxship.simulate(s, x0, jaxship.Control(0.1, 80.0), dt=0.2, steps=100)
    traj = jax.vmap(run)(ships)
    assert traj.r.shape == (2, 101)
    assert not np.allclose(traj.r[0], traj.r[1])
    # each member of the batch is the single run of its ship
    for i, y_v in enumerate((-0.0116, -0.0130)):
        one = run(sr108_mss.replace(Y_v=y_v))
        np.testing.assert_allclose(np.asarray(traj.state.to_vector())[i], np.asarray(one.state.to_vector()),
                                   rtol=1e-12, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["Y_v", "N_r", "K_phi", "c_Rrrv", "GM"])
def test_grad_matches_central_differences(sr108_mss, name):
    loss = jax.jit(loss_fn(sr108_mss))
    params = sr108_mss.params
    g = trajectory_gradient(False)[name]
    h = 1e-5 * abs(float(params[name]))
    plus = loss({**params, name: params[name] + h})
    minus = loss({**params, name: params[name] - h})
    fd = (plus - minus) / (2 * h)
    assert float(g) != 0.0
    assert float(g) == pytest.approx(float(fd), rel=1e-6)


@pytest.mark.slow
def test_grad_with_checkpointing_equals_plain():
    a, b = trajectory_gradient(False), trajectory_gradient(True)
    for k in ("N_r", "Y_v", "A_R", "K_p"):
        assert float(a[k]) == pytest.approx(float(b[k]), rel=1e-12)


def test_controller_runs_closed_loop_in_one_scan(sr108_mss):
    """A heading-hold P controller as a pure (t, state, cstate) function."""
    target = math.radians(20.0)

    def autopilot(t, x, count):
        return jaxship.Control(jnp.clip(2.0 * (target - x.psi) - 20.0 * x.r, -0.17, 0.17), 80.0), count + 1

    x0 = sr108_mss.initial_state(u=8.0, n=80.0)
    traj = jax.jit(lambda x: jaxship.simulate(sr108_mss, x, autopilot, dt=0.2, steps=1500,
                                              controller_state=jnp.array(0)))(x0)
    assert abs(float(traj.psi[-1]) - target) < math.radians(0.5)
    assert traj.delta_c.shape == traj.psi.shape


def test_control_array_length_checked(sr108_mss):
    x0 = sr108_mss.initial_state(u=8.0, n=80.0)
    with pytest.raises(ValueError, match="samples"):
        jaxship.simulate(sr108_mss, x0, jaxship.Control(jnp.zeros(7), jnp.full(7, 80.0)), dt=0.1, steps=10)


def test_unknown_method_is_named(sr108_mss):
    with pytest.raises(ValueError, match="rk45"):
        jaxship.simulate(sr108_mss, sr108_mss.initial_state(u=8.0, n=80.0), [0.0, 80.0], steps=2, method="rk45")


# --- errors that name what is wrong ---------------------------------------------------------

def write_ship(tmp_path, drop=None, add=None):
    text = jaxship.load_ship("sr108").to_toml()
    lines = [ln for ln in text.splitlines() if drop is None or not ln.startswith(f"{drop} =")]
    if add:
        lines = [ln for ln in lines if not ln.startswith(add.split(" =")[0] + " =")]
    if add:
        idx = lines.index("[hull]") + 1
        lines.insert(idx, add)
    path = tmp_path / "ship.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_ship_file_round_trip(tmp_path):
    ship = jaxship.load_ship("sr108-mss")
    path = tmp_path / "copy.toml"
    ship.to_toml(path)
    again = jaxship.load_ship(path)
    assert again.params.keys() == ship.params.keys()
    for k in ship.params:
        assert float(again.params[k]) == float(ship.params[k]), k


def test_missing_coefficient_is_named(tmp_path):
    path = write_ship(tmp_path, drop="N_vvr")
    with pytest.raises(jaxship.ShipFileError, match=r"N_vvr.*\[hull\]") as err:
        jaxship.load_ship(path)
    assert str(path) in str(err.value)


def test_unknown_coefficient_is_named(tmp_path):
    path = write_ship(tmp_path, add="N_vvvv = 0.1")
    with pytest.raises(jaxship.ShipFileError, match="N_vvvv"):
        jaxship.load_ship(path)


def test_non_numeric_coefficient_is_named(tmp_path):
    path = write_ship(tmp_path, add='Y_rrr = "big"')
    with pytest.raises(jaxship.ShipFileError, match="Y_rrr"):
        jaxship.load_ship(path)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_coefficient_names_file_section_and_key(tmp_path, value):
    """README: a non-finite value is an error naming the file, section and key (TOML spells nan, inf)."""
    path = write_ship(tmp_path, add=f"N_rrr = {value}")
    with pytest.raises(jaxship.ShipFileError, match=r"\[hull\] N_rrr is not finite") as err:
        jaxship.load_ship(path)
    assert str(path) in str(err.value)


def test_unknown_ship_lists_builtins():
    with pytest.raises(jaxship.ShipFileError, match="sr108-mss"):
        jaxship.load_ship("titanic")


def test_nan_initial_state_is_named(sr108_mss):
    with pytest.raises(jaxship.StateError, match="'phi'"):
        sr108_mss.initial_state(u=8.0, n=80.0, phi=float("nan"))
    with pytest.raises(jaxship.StateError, match="yaw_rate|unknown"):
        sr108_mss.initial_state(u=8.0, n=80.0, yaw_rate=0.1)


def test_zero_speed_is_refused_with_the_reason(sr108_mss):
    with pytest.raises(jaxship.StateError, match="prime system"):
        sr108_mss.initial_state(u=0.0, n=80.0)
    with pytest.raises(jaxship.StateError, match="u: surge speed"):
        sr108_mss.initial_state(u=-3.0, v=0.5, n=80.0)
    with pytest.raises(jaxship.StateError, match="n: shaft speed"):
        sr108_mss.initial_state(u=8.0, n=0.0)


def test_non_finite_rollout_reports_the_step(sr108_mss):
    # An absurd restoring arm makes roll diverge; the error must say when.
    ship = sr108_mss.replace(GM=-300.0)
    x0 = ship.initial_state(u=8.0, n=80.0, phi=0.01)
    with pytest.raises(jaxship.NonFiniteRolloutError, match=r"step \d+") as err:
        jaxship.simulate(ship, x0, jaxship.Control(0.0, 80.0), dt=0.5, steps=2000)
    k = err.value.step
    assert 0 < k < 2000
    traj = jaxship.simulate(ship, x0, jaxship.Control(0.0, 80.0), dt=0.5, steps=2000, check=False)
    vec = np.asarray(traj.state.to_vector())
    assert np.all(np.isfinite(vec[:k])) and not np.all(np.isfinite(vec[k]))
    # README: the error names the field(s): exactly those non-finite at that step, in the message too
    from jaxship.state import STATE_FIELDS
    bad = [f for f, v in zip(STATE_FIELDS, vec[k]) if not np.isfinite(v)]
    assert bad and list(err.value.fields) == bad
    for f in bad:
        assert re.search(rf"\b{f}\b", str(err.value)), (f, str(err.value))


# --- rigid body and kinematics (paper eq. 4-6, 9-10, 14-19) ----------------------------------

def test_6dof_equations_reduce_to_4dof():
    rng = np.random.default_rng(3)
    for _ in range(20):
        m, xg, zg, ix, iy, iz = rng.uniform(0.5, 2.0, 6)
        u, v, p, r, ud, vd, pd, rd = rng.normal(size=8)
        nu = jnp.array([u, v, 0.0, p, 0.0, r])
        nud = jnp.array([ud, vd, 0.0, pd, 0.0, rd])
        full = rigid_body.newton_euler_6dof(m, (xg, 0.0, zg), (ix, iy, iz), nu, nud)
        nu4, nud4 = jnp.array([u, v, p, r]), jnp.array([ud, vd, pd, rd])
        red = rigid_body.mass_matrix_4dof(m, xg, zg, ix, iz) @ nud4 + rigid_body.coriolis_4dof(m, xg, zg, nu4) @ nu4
        np.testing.assert_allclose(red, full[jnp.array([0, 1, 3, 5])], rtol=1e-12, atol=1e-12)
        # and eq. 19 written out (sway with +m u r, as eq. 4 and 17 give)
        eq19 = jnp.array([
            m * (ud - v * r - xg * r**2 + zg * p * r),
            m * (vd + u * r - zg * pd + xg * rd),
            ix * pd - m * zg * (u * r + vd),
            iz * rd + m * xg * (u * r + vd),
        ])
        np.testing.assert_allclose(red, eq19, rtol=1e-12, atol=1e-12)


def test_6dof_matrix_form_equals_component_form():
    rng = np.random.default_rng(4)
    m, ix, iy, iz = 1.3, 0.7, 1.1, 1.6
    rg = tuple(rng.normal(size=3))
    nu, nud = rng.normal(size=6), rng.normal(size=6)
    lhs = rigid_body.mass_matrix_6dof(m, rg, (ix, iy, iz)) @ nud + rigid_body.coriolis_6dof(m, rg, (ix, iy, iz), nu) @ nu
    np.testing.assert_allclose(lhs, rigid_body.newton_euler_6dof(m, rg, (ix, iy, iz), nu, nud), rtol=1e-12, atol=1e-12)
    C = rigid_body.coriolis_6dof(m, rg, (ix, iy, iz), nu)
    assert float(nu @ C @ nu) == pytest.approx(0.0, abs=1e-12)  # Coriolis does no work


def test_kinematics_reduce_to_4dof():
    rng = np.random.default_rng(5)
    for _ in range(20):
        u, v, p, r = rng.normal(size=4)
        phi, psi = rng.uniform(-0.5, 0.5), rng.uniform(-3, 3)
        eta_dot = kinematics.J(jnp.array([0, 0, 0, phi, 0.0, psi])) @ jnp.array([u, v, 0, p, 0, r])
        xd, yd, phid, psid = kinematics.rates_4dof(u, v, p, r, phi, psi)
        np.testing.assert_allclose([xd, yd, phid, psid], eta_dot[jnp.array([0, 1, 3, 5])], rtol=1e-12, atol=1e-14)
        R = kinematics.rotation(phi, 0.3, psi)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)


# --- command line ---------------------------------------------------------------------------

@pytest.mark.slow
def test_cli_simulate_writes_csv_and_png(tmp_path):
    out, png = tmp_path / "run.csv", tmp_path / "run.png"
    res = subprocess.run([sys.executable, "-m", "jaxship.cli", "simulate", "sr108-mss", "--duration", "60",
                          "--dt", "0.5", "--rudder", "10", "--out", str(out), "--plot", str(png)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert [h.split(" [")[0] for h in header[:11]] == ["t", "u", "v", "r", "p", "phi", "psi", "x", "y", "delta", "n"]
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows.shape == (121, 13)
    assert rows[-1, 9] == pytest.approx(math.radians(10.0), rel=1e-6)  # radians in the file
    assert png.stat().st_size > 10_000
    # the numbers are the run's: the same rollout through the API (8 m/s, 80 rpm, 10 deg from t = 0)
    ship = jaxship.load_ship("sr108-mss")
    ref = jaxship.simulate(ship, ship.initial_state(u=8.0, n=80.0), jaxship.Control(math.radians(10.0), 80.0),
                           dt=0.5, steps=120)
    names = [h.split(" [")[0] for h in header]
    for name in ("t", "u", "v", "r", "p", "phi", "psi", "x", "y", "delta", "n"):
        want = np.asarray(getattr(ref, name))
        np.testing.assert_allclose(rows[:, names.index(name)], want, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(want).max()),
                                   err_msg=name)


@pytest.mark.slow
def test_cli_help_explains_units():
    res = subprocess.run([sys.executable, "-m", "jaxship.cli", "simulate", "--help"], capture_output=True, text=True)
    assert "radians" in res.stdout and "starboard" in res.stdout
    res = subprocess.run([sys.executable, "-m", "jaxship.cli", "--help"], capture_output=True, text=True)
    assert "SNAME" in res.stdout
    from jaxship.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        text = p.format_help()
        assert ("starboard" in text) or ("radians" in text), f"`jaxship {name} --help` states no sign or unit convention"


def test_cli_bad_ship_file_is_a_clear_error(tmp_path):
    path = write_ship(tmp_path, drop="K_p")
    res = subprocess.run([sys.executable, "-m", "jaxship.cli", "simulate", str(path), "--duration", "1"],
                         capture_output=True, text=True)
    assert res.returncode == 2
    assert "K_p" in res.stderr and "Traceback" not in res.stderr
