"""Blanke & Jensen structure (paper eq. 32-38) with hand-made coefficient sets
whose answers are known. None of these sets is Blanke & Jensen's ship."""

import math
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import linear, manoeuvres, rigid_body, ships
from jaxship.models import blanke_jensen as bj
from jaxship.ship import Ship

DATA = Path(__file__).resolve().parent / "data"


def ship_from(data, origin="test"):
    model, params, groups, meta = ships.parse(data, origin)
    return Ship(model, params, groups, meta)


def base_data(name="bj_restoring_only.toml"):
    with open(DATA / name, "rb") as fh:
        return tomllib.load(fh)


def roll_period(traj):
    """Mean period from upward zero crossings of phi (linear interpolation)."""
    t = np.asarray(traj.t)
    phi = np.asarray(traj.phi)
    k = np.flatnonzero((phi[:-1] < 0) & (phi[1:] >= 0))
    tc = t[k] - phi[k] * (t[k + 1] - t[k]) / (phi[k + 1] - phi[k])
    return float(np.mean(np.diff(tc)))


@pytest.fixture(scope="module")
def restoring_only():
    return jaxship.load_ship(DATA / "bj_restoring_only.toml")


@jax.jit
def _free_roll_jit(ship, x0):
    return jaxship.simulate(ship, x0, jaxship.constant_control(0.0, 80.0), dt=0.1, steps=1200, check=False)


def _free_roll(ship, phi0=0.01):
    """120 s of free roll from phi0 at 8 m/s (one compile per ship structure)."""
    return _free_roll_jit(ship, ship.initial_state(u=8.0, n=80.0, phi=phi0))


def _si_inertia(P, prime_value):
    return prime_value * 0.5 * P["rho"] * P["L"] ** 5


def test_missing_coefficients_default_to_zero(restoring_only):
    P = restoring_only.params
    for name in ("Y_v", "N_r", "K_pabsp", "X_0", "Y_vdot", "N_ext", "table_phi_1"):
        assert float(P[name]) == 0.0
    assert restoring_only.groups["Y_vabsr"] == "sway"


def test_pure_restoring_gives_the_roll_period_of_gm_and_inertia(restoring_only):
    P = restoring_only.params
    expected = 2 * math.pi * math.sqrt(_si_inertia(P, P["I_x"]) / (P["rho"] * P["g"] * P["nabla"] * P["GM"]))
    assert roll_period(_free_roll(restoring_only)) == pytest.approx(expected, rel=2e-4)


def test_roll_about_a_raised_centre_of_gravity_and_with_added_inertia(restoring_only):
    """Sway is free and force-free: m(v_dot - z_G p_dot) = 0 leaves the roll
    inertia I_x - m z_G^2 (plus -K_pdot added inertia)."""
    P = restoring_only.params
    z_G, K_pdot = -0.02, -0.0000034
    ship = restoring_only.replace(z_G=np.float64(z_G), K_pdot=np.float64(K_pdot))
    I = _si_inertia(P, P["I_x"] - K_pdot - P["m"] * z_G**2)
    expected = 2 * math.pi * math.sqrt(I / (P["rho"] * P["g"] * P["nabla"] * P["GM"]))
    assert roll_period(_free_roll(ship, phi0=0.002)) == pytest.approx(expected, rel=2e-4)


@pytest.mark.slow
def test_gz_table_has_slope_gm_at_zero_and_follows_its_points():
    ship = jaxship.load_ship(DATA / "bj_gz_table.toml")
    P = ship.params
    assert float(jax.grad(lambda f: bj.gz(P, f))(0.0)) == pytest.approx(float(P["GM"]), rel=1e-14)
    for k in range(1, 7):
        assert float(bj.gz(P, P[f"table_phi_{k}"])) == pytest.approx(float(P[f"table_GZ_{k}"]), abs=1e-14)
    grid = np.radians(np.linspace(-50, 50, 201))
    got = np.asarray(jax.jit(jax.vmap(lambda f: bj.gz(P, f)))(grid))
    np.testing.assert_allclose(got, -got[::-1], atol=1e-15)  # odd
    cubic = 0.3 * grid - 0.35 * grid**3  # the curve the points were taken from
    inner = np.abs(grid) <= np.radians(40.0)
    assert np.max(np.abs(got - cubic)[inner]) < 5e-4  # 0.5 mm inside the table
    assert np.max(np.abs(got - cubic)) < 5e-3  # the last segment ends on a chord slope
    # same small-angle roll period as the polynomial (pure GM phi) ship
    poly = jaxship.load_ship(DATA / "bj_restoring_only.toml")
    assert roll_period(_free_roll(ship, 0.002)) == pytest.approx(roll_period(_free_roll(poly, 0.002)), rel=1e-3)


def test_large_heel_uses_the_curve_not_gm(restoring_only):
    """Polynomial GZ with a softening cubic: the large-amplitude roll period is
    longer than the small-amplitude one (GM phi alone would make them equal)."""
    soft = restoring_only.replace(GZ_phi3=np.float64(-0.35))
    small = roll_period(_free_roll(soft, 0.005))
    large = roll_period(_free_roll(soft, math.radians(30.0)))
    assert small == pytest.approx(roll_period(_free_roll(restoring_only, 0.005)), rel=1e-3)
    assert large > 1.1 * small


def test_bad_restoring_tables_and_unknown_terms_are_errors():
    data = base_data("bj_gz_table.toml")
    data["restoring"]["table_phi_3_deg"] = 2.0
    with pytest.raises(jaxship.ShipFileError, match="must increase"):
        ship_from(data)
    data = base_data("bj_gz_table.toml")
    data["restoring"]["GZ_phi3"] = -0.1
    with pytest.raises(jaxship.ShipFileError, match="not both"):
        ship_from(data)
    data = base_data("bj_gz_table.toml")
    del data["restoring"]["table_phi_2_deg"]
    with pytest.raises(jaxship.ShipFileError, match="no gaps|without table_phi_2"):
        ship_from(data)
    data = base_data()
    data["sway"] = {"Y_vv_abs": 0.1}
    with pytest.raises(jaxship.ShipFileError, match=r"unknown key 'Y_vv_abs' in \[sway\].*Y_vabsv"):
        ship_from(data)


def test_rigid_body_heeled_forms_reduce_to_eq_16_17_and_scale_with_cos_phi():
    m, xg, zg, ix, iz = 2.0, 0.3, -0.7, 5.0, 6.0
    nu = jnp.array([3.0, 0.4, 0.05, 0.1])
    np.testing.assert_allclose(rigid_body.coriolis_forces_4dof_heeled(m, xg, zg, nu, 0.0),
                               rigid_body.coriolis_4dof(m, xg, zg, nu) @ nu, rtol=1e-14)
    np.testing.assert_allclose(rigid_body.mass_matrix_4dof_heeled(m, xg, zg, ix, iz, 0.0),
                               rigid_body.mass_matrix_4dof(m, xg, zg, ix, iz), rtol=1e-14)
    M60 = rigid_body.mass_matrix_4dof_heeled(m, xg, zg, ix, iz, math.pi / 3)
    assert float(M60[1, 2]) == pytest.approx(-m * zg * 0.5, rel=1e-12)


def sn_equivalent(sr108, op):
    """A Blanke & Jensen set with only linear terms, chosen so that its linear
    model is exactly Son & Nomoto's SR108 at this straight-running point:
    added mass from m_x, m_y, J_x, J_z and their arms, the Coriolis difference
    (Son & Nomoto's (m + m_x) u r and m_x l_x u r) moved into Y_r and K_r, and
    the linearised rudder folded into the v, r and delta coefficients."""
    P = sr108.params
    U, n = float(op.state.u), float(op.state.n)
    dFd, dFv, dFr = (float(a) for a in linear.son_nomoto_rudder_derivatives(P, U, 1.0, 0.0, n))
    arm = {"Y": 1 + P["a_H"], "K": -(1 + P["a_H"]) * P["z_R"], "N": P["x_R"] + P["a_H"] * P["x_H"]}
    coriolis = {"Y": -P["m_x"], "K": P["m_x"] * P["l_x"], "N": 0.0}
    data = base_data()
    data["name"] = "bj-sn-equivalent"
    data["particulars"].update(L=P["L"], rho=P["rho"], g=P["g"], nabla=P["nabla"], GM=P["GM"], U_norm=U, n_norm=n)
    data["mass"].update(m=P["m"], I_x=P["I_x"], I_z=P["I_z"])
    my = P["m_y"]
    data["added_mass"] = {"X_udot": -P["m_x"], "Y_vdot": -my, "Y_pdot": my * P["l_y"], "Y_rdot": -my * P["alpha_y"],
                          "K_vdot": my * P["l_y"], "K_pdot": -P["J_x"], "N_vdot": -my * P["alpha_y"], "N_rdot": -P["J_z"]}
    data["surge"] = {"X_u": -0.003, "X_n": 0.002}
    for c, section in (("Y", "sway"), ("K", "roll"), ("N", "yaw")):
        data[section] = {f"{c}_v": P[f"{c}_v"] + arm[c] * dFv, f"{c}_p": P[f"{c}_p"],
                         f"{c}_r": P[f"{c}_r"] + arm[c] * dFr + coriolis[c], f"{c}_phi": P[f"{c}_phi"],
                         f"{c}_delta": arm[c] * dFd}
    data["restoring"] = {}
    return data


@pytest.fixture(scope="module")
def sn_pair(sr108):
    op = linear.straight_running(sr108, froude=0.2)
    return op, ship_from(sn_equivalent(sr108, op))


@pytest.mark.slow
def test_linear_terms_reproduce_son_nomoto_linear_model_and_analytic_form(sr108, sn_pair):
    op, ship = sn_pair
    assert float(linear.residual(ship, op)) < 1e-14  # straight running at U_norm, n_norm
    j_bj = linear.linearize(ship, op)
    j_sn = linear.linearize(sr108, op)
    a_bj = linear.linearize(ship, op, "analytic")
    scale = np.abs(np.asarray(j_sn.A)).max(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    assert np.max(np.abs(np.asarray(j_bj.A - j_sn.A)) / scale) < 1e-12
    assert np.max(np.abs(np.asarray(j_bj.A - a_bj.A)) / scale) < 1e-13
    np.testing.assert_allclose(np.asarray(j_bj.B), np.asarray(j_sn.B), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(j_bj.B), np.asarray(a_bj.B), rtol=1e-13)


def test_analytic_form_off_design_speed_carries_the_u_a_couplings(sn_pair):
    """At U != U_norm the Delta u' terms of eq. 41 (here Y_vu, Y_pu, Y_ru,
    Y_deltau and the propeller term Y_deltan) enter F and G."""
    op, ship = sn_pair
    ship = ship.replace(Y_vu=np.float64(-0.004), K_pu=np.float64(-1e-6), N_ru=np.float64(-0.0005),
                        Y_deltau=np.float64(0.001), N_deltan=np.float64(-0.0004))
    op2 = linear.operating_point(op.state._replace(u=jnp.asarray(9.5), n=jnp.asarray(90.0)))
    j = linear.linearize(ship, op2)
    a = linear.linearize(ship, op2, "analytic")
    scale = np.abs(np.asarray(j.A)).max(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    assert np.max(np.abs(np.asarray(j.A - a.A)) / scale) < 1e-13
    np.testing.assert_allclose(np.asarray(j.B), np.asarray(a.B), rtol=1e-13, atol=1e-18)


@pytest.fixture(scope="module")
def symmetric_ship(sr108, sn_pair):
    op, ship = sn_pair
    return op, ship.replace(Y_vabsv=np.float64(-0.04), Y_rrr=np.float64(0.002), N_vabsr=np.float64(-0.01),
                            K_pabsp=np.float64(-2e-5), Y_deltadeltadelta=np.float64(0.001),
                            N_vrr=np.float64(0.002), X_vv=np.float64(-0.004), X_deltadelta=np.float64(-0.001),
                            X_pp=np.float64(-0.0001), GZ_phi3=np.float64(-0.2))


@pytest.mark.slow
def test_mirror_symmetric_set_turns_mirror_image(symmetric_ship):
    op, ship = symmetric_ship
    tr = manoeuvres.turning(ship, rudder_deg=jnp.array([20.0, -20.0]), x0=op.state, n=float(op.state.n),
                            dt=0.5, duration=200.0)
    for name, sign in (("u", 1), ("v", -1), ("r", -1), ("p", -1), ("phi", -1), ("psi", -1), ("x", 1), ("y", -1)):
        a = np.asarray(getattr(tr, name))
        np.testing.assert_allclose(a[0], sign * a[1], rtol=1e-10, atol=1e-12)
    assert float(tr.r[0, -1]) > 0 and float(tr.u[0, -1]) < float(op.state.u)  # turns, loses speed


@pytest.mark.slow
def test_runs_manoeuvres_batched_and_differentiates(symmetric_ship):
    op, ship = symmetric_ship
    zz = manoeuvres.zigzag(ship, rudder_deg=jnp.array([10.0, 20.0]), switch_deg=jnp.array([10.0, 20.0]),
                           x0=op.state, n=float(op.state.n), dt=0.5, duration=300.0)
    assert np.all(np.isfinite(np.asarray(zz.psi)))
    assert np.max(np.asarray(zz.psi[0])) > math.radians(10.0)
    # a member of the batch is the single run (the 20/20 one: a different rule and amplitude)
    one = manoeuvres.zigzag(ship, rudder_deg=20.0, switch_deg=20.0, x0=op.state, n=float(op.state.n), dt=0.5,
                            duration=300.0)
    np.testing.assert_allclose(np.asarray(zz.state.to_vector())[1], np.asarray(one.state.to_vector()),
                               rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(np.asarray(zz.delta_c)[1], np.asarray(one.delta_c), rtol=0, atol=1e-12)   # not bitwise: XLA differs across CPUs
    assert np.ptp(np.asarray(one.delta_c)) == pytest.approx(math.radians(40.0))   # it did zigzag

    def heading(N_delta):
        s = ship.replace(N_delta=N_delta)
        tr = jaxship.simulate(s, op.state, jaxship.constant_control(math.radians(10.0), float(op.state.n)),
                              dt=0.5, steps=100, check=False)
        return tr.psi[-1]

    g = jax.jit(jax.grad(heading))(ship.params["N_delta"])
    heading = jax.jit(heading)
    h = 1e-7
    fd = (heading(ship.params["N_delta"] + h) - heading(ship.params["N_delta"] - h)) / (2 * h)
    assert float(g) == pytest.approx(float(fd), rel=1e-5)


@pytest.mark.slow
def test_float32_rollout_tracks_float64(symmetric_ship):
    op, ship = symmetric_ship
    tr64 = manoeuvres.turning(ship, rudder_deg=jnp.array([20.0, -20.0]), x0=op.state, n=float(op.state.n),
                              dt=0.5, duration=200.0)  # the mirror test's compiled call
    with jax.enable_x64(False):
        s32 = Ship(ship.model, {k: np.float32(v) for k, v in ship.params.items()}, ship.groups, ship.meta)
        x0 = jaxship.State(*(jnp.asarray(np.float32(a)) for a in op.state))
        tr32 = manoeuvres.turning(s32, rudder_deg=20.0, x0=x0, n=float(op.state.n), dt=0.5, duration=200.0)
        assert tr32.psi.dtype == jnp.float32
    assert float(tr32.psi[-1]) == pytest.approx(float(tr64.psi[0, -1]), rel=1e-4)


def test_zero_speed_is_a_named_state_error(restoring_only):
    with pytest.raises(jaxship.StateError, match="U = 0"):
        restoring_only.initial_state(u=0.0, n=80.0)
