"""The linear 5-state model (paper eq. 39-42): jacobian against analytic A, B,
finite differences, operating points, control quantities, the linear ship."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import linear
from jaxship.linear.linearize import reduced_model
from jaxship.models import son_nomoto
from jaxship.state import Control


@pytest.fixture(scope="session")
def op02(sr108):
    return linear.straight_running(sr108, froude=0.2)


@pytest.fixture(scope="session")
def lin02(sr108, op02):
    return linear.linearize(sr108, op02)


@pytest.fixture(scope="session")
def turn10(sr108, op02):
    return linear.steady_turn(sr108, math.radians(10.0), float(op02.state.n), settle_time=1200.0, dt=1.0)


def test_straight_running_is_an_equilibrium_at_the_requested_speed(sr108, op02):
    U = float(op02.state.u)
    assert U == pytest.approx(0.2 * math.sqrt(9.81 * 175.0), rel=1e-12)
    assert float(linear.residual(sr108, op02)) < 1e-12
    # Table 3 b): 79.10 rpm for Fn 0.2 (the reference note's check, to 0.1%)
    assert float(op02.state.n) == pytest.approx(79.10, rel=2e-3)
    back = linear.straight_running(sr108, n=float(op02.state.n))
    assert float(back.state.u) == pytest.approx(U, rel=1e-10)


@pytest.mark.slow
@pytest.mark.parametrize("ship_name,froude", [("sr108", 0.2), ("sr108", 0.3), ("sr108-mss", 0.25)])
def test_jacobian_equals_analytic_to_machine_precision(ship_name, froude):
    ship = jaxship.load_ship(ship_name)
    op = linear.straight_running(ship, froude=froude)
    jac = linear.linearize(ship, op, "jacobian")
    ana = linear.linearize(ship, op, "analytic")
    scale_A = np.abs(np.asarray(jac.A)).max(axis=0)  # per column: columns have different units
    scale_A = np.where(scale_A > 0, scale_A, 1.0)
    assert np.max(np.abs(np.asarray(jac.A - ana.A)) / scale_A) < 1e-13
    assert np.max(np.abs(np.asarray(jac.B - ana.B))) < 1e-14 * np.abs(np.asarray(jac.B)).max()


@pytest.mark.slow
def test_jacobian_equals_analytic_with_the_centre_of_gravity_off_the_origin(sr108, lin02):
    """Every built-in Son & Nomoto ship has x_G = 0, where the -Y x_G row operation of
    eq. 31 (in the nonlinear model and in the analytic F, G) cannot show its sign."""
    ship = sr108.replace(x_G=0.02)
    op = linear.straight_running(ship, froude=0.2)
    jac = linear.linearize(ship, op, "jacobian")
    ana = linear.linearize(ship, op, "analytic")
    scale_A = np.abs(np.asarray(jac.A)).max(axis=0)
    scale_A = np.where(scale_A > 0, scale_A, 1.0)
    assert np.max(np.abs(np.asarray(jac.A - ana.A)) / scale_A) < 1e-13
    assert np.max(np.abs(np.asarray(jac.B - ana.B))) < 1e-14 * np.abs(np.asarray(jac.B)).max()
    # not trivial: x_G moves the yaw row by far more than the tolerance
    assert np.max(np.abs(np.asarray(jac.A - lin02.A))[2] / scale_A) > 1e-3


def test_printed_form_leaves_out_exactly_the_rudder_inflow_terms(sr108, op02, lin02):
    """Eq. 41 as printed has only hull coefficients in F. The jacobian also has
    the rudder force's dependence on v' and r' through alpha_R. The difference
    must be that and nothing else: predicted here from finite differences of
    the model's own rudder function (one-sided in v, the gamma_neg branch the
    model takes at v = 0)."""
    printed = linear.linearize(sr108, op02, "printed")
    diff = np.asarray(lin02.A - printed.A)
    P = sr108.params
    U = float(op02.state.u)
    n_rps = float(op02.state.n) / 60.0
    h = 1e-6

    def FN(v, r):
        return float(son_nomoto.rudder_and_propeller(P, U, 1.0, v, r, 0.0, n_rps)[0])

    dv = (FN(0.0, 0.0) - FN(-h, 0.0)) / h
    dr = (FN(0.0, h) - FN(0.0, -h)) / (2 * h)
    arms = np.array([1 + P["a_H"], -(1 + P["a_H"]) * P["z_R"], P["x_R"] + P["a_H"] * P["x_H"]])
    dF = np.zeros((3, 5))
    dF[:, 0] = arms * dv
    dF[:, 2] = arms * dr
    M = son_nomoto.mass_matrix(P)[1:, 1:]
    predicted, _ = linear.prime_to_si(M, jnp.asarray(dF), jnp.zeros(3), U, P["L"])
    predicted = np.asarray(predicted).copy()
    predicted[3:] = 0.0  # prime_to_si adds the kinematic rows; they cancel in the difference
    np.testing.assert_allclose(diff, predicted, rtol=1e-6, atol=1e-9)
    # The left-out terms matter: a few percent of the sway and yaw damping.
    A = np.asarray(lin02.A)
    assert abs(diff[2, 2] / A[2, 2]) > 0.05
    assert np.allclose(np.asarray(lin02.B), np.asarray(printed.B), rtol=0, atol=1e-15)
    ev_j = np.sort(linear.eigenvalues(lin02).real)
    ev_s = np.sort(linear.eigenvalues(printed).real)
    assert np.max(np.abs(ev_j - ev_s)) > 1e-3  # the spiral mode moves visibly


def _fd_reduced(ship, op, h=1e-6):
    """Central differences; at v = 0 a second-order backward difference in v,
    because the two-sided flow straightening gamma has a kink there and the
    model (and so its jacobian) takes the v <= 0 branch."""
    f, x5, delta = reduced_model(ship, op)
    f = jax.jit(f)
    A = np.zeros((5, 5))
    for j in range(5):
        e = jnp.zeros(5).at[j].set(h)
        if j == 0 and float(x5[0]) == 0.0:
            A[:, j] = (3 * np.asarray(f(x5, delta)) - 4 * np.asarray(f(x5 - e, delta))
                       + np.asarray(f(x5 - 2 * e, delta))) / (2 * h)
        else:
            A[:, j] = (np.asarray(f(x5 + e, delta)) - np.asarray(f(x5 - e, delta))) / (2 * h)
    B = (np.asarray(f(x5, delta + h)) - np.asarray(f(x5, delta - h))) / (2 * h)
    return A, B


@pytest.mark.slow
def test_steady_turn_is_an_equilibrium_and_the_jacobian_matches_finite_differences(sr108, turn10):
    s = turn10.state
    assert float(linear.residual(sr108, turn10)) < 1e-10
    assert float(s.r) > 0 and float(s.phi) < 0  # starboard turn, heeled outward (to port)
    lin = linear.linearize(sr108, turn10)
    A_fd, B_fd = _fd_reduced(sr108, turn10)
    np.testing.assert_allclose(np.asarray(lin.A), A_fd, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(np.asarray(lin.B)[:, 0], B_fd, rtol=1e-5, atol=1e-9)
    # kinematic rows at a heeled, turning point: psi_dot = r cos(phi)
    A = np.asarray(lin.A)
    assert A[4, 2] == pytest.approx(math.cos(float(s.phi)), rel=1e-14)
    assert A[4, 3] == pytest.approx(-float(s.r) * math.sin(float(s.phi)), rel=1e-12)
    with pytest.raises(ValueError, match="straight running"):
        linear.linearize(sr108, turn10, "analytic")


def test_heeled_ship_linearises_at_a_non_equilibrium_point(sr108, op02):
    op = linear.operating_point(op02.state._replace(phi=jnp.asarray(math.radians(5.0))), op02.control)
    lin = linear.linearize(sr108, op)
    assert np.asarray(lin.f0)[1] < 0  # the restoring moment rights the ship
    A_fd, _ = _fd_reduced(sr108, op)
    np.testing.assert_allclose(np.asarray(lin.A), A_fd, rtol=1e-5, atol=1e-9)


def test_sr108_at_froude_02_is_stable_with_a_lightly_damped_roll_mode(lin02):
    ev = linear.eigenvalues(lin02)
    assert np.sum(np.abs(ev) < 1e-12) == 1  # heading integrator
    assert np.all(ev[np.abs(ev) > 1e-12].real < 0)
    rm = linear.roll_mode(lin02)
    # README / docs/linear.md: eigenvalues -0.1430, -0.01245, -0.01122 +- 0.2203j, 0;
    # roll omega_n = 0.2206 rad/s, zeta = 0.051 (each to the digits printed)
    ev_sorted = sorted(ev, key=lambda z: (z.real, z.imag))
    assert ev_sorted[0].real == pytest.approx(-0.1430, abs=5e-5)
    assert ev_sorted[1].real == pytest.approx(-0.01245, abs=5e-6)
    osc = [z for z in ev if abs(z.imag) > 1e-9]
    np.testing.assert_allclose(sorted(np.imag(osc)), [-0.2203, 0.2203], rtol=0, atol=5e-5)
    np.testing.assert_allclose(np.real(osc), [-0.01122, -0.01122], rtol=0, atol=5e-6)
    assert rm.natural_frequency == pytest.approx(0.2206, abs=5e-5)
    assert rm.damping_ratio == pytest.approx(0.051, abs=5e-4)
    assert rm.period == pytest.approx(2 * math.pi / abs(rm.eigenvalue.imag))
    # The hydrostatic estimate omega^2 = rho g nabla GM / (I_x + J_x) (no sway
    # coupling, no hydrodynamic K_phi) lands within 25% of the coupled mode.
    P = jaxship.load_ship("sr108").params
    Ix = (P["I_x"] + P["J_x"]) * 0.5 * P["rho"] * P["L"] ** 5
    w_hydro = math.sqrt(P["rho"] * P["g"] * P["nabla"] * P["GM"] / Ix)
    assert rm.natural_frequency == pytest.approx(w_hydro, rel=0.25)
    # and exactly the coupled mode: omega_n = |lambda|, zeta = -Re(lambda)/|lambda|
    assert rm.natural_frequency == pytest.approx(abs(rm.eigenvalue), rel=1e-12)
    assert rm.damping_ratio == pytest.approx(-rm.eigenvalue.real / abs(rm.eigenvalue), rel=1e-12)


def test_transfer_functions_match_the_state_space_and_roll_is_non_minimum_phase(lin02):
    omega = np.array([0.003, 0.05, 0.2, 1.0])
    A = np.asarray(lin02.A)
    B = np.asarray(lin02.B)
    for out in ("r", "phi", "v", "p"):
        tf = linear.transfer_function(lin02, out)
        i = linear.STATES.index(out)
        direct = np.array([np.linalg.solve(1j * w * np.eye(5) - A, B)[i, 0] for w in omega])
        np.testing.assert_allclose(tf(1j * omega), direct, rtol=1e-8)
        np.testing.assert_allclose(np.asarray(linear.frequency_response(lin02, out, omega)), direct, rtol=1e-10)
    dc = -np.linalg.solve(A[:4, :4], B[:4, 0])
    assert linear.transfer_function(lin02, "r").dc_gain == pytest.approx(dc[2], rel=1e-9)
    zr = linear.transfer_function(lin02, "r").zeros
    zphi = linear.transfer_function(lin02, "phi").zeros
    assert np.all(zr.real < 0)
    rhp = zphi[(zphi.real > 0) & (np.abs(zphi.imag) < 1e-12)]
    assert rhp.size == 1
    assert float(rhp[0].real) == pytest.approx(0.229, abs=5e-4)   # README: s = +0.229 rad/s
    # the non-minimum-phase zero shows as an initial heel into the turn
    t, phi = linear.step_response(lin02, "phi", duration=60.0, dt=0.5)
    assert np.max(np.asarray(phi)[:20]) > 0 and float(phi[-1]) < 0


@pytest.mark.slow
def test_nomoto_fit_recovers_a_known_second_order_model(lin02):
    """Decouple roll from SR108's A: rudder -> yaw rate is then exactly
    Nomoto's second-order form, with K, T1, T2, T3 from the 2x2 sway-yaw block."""
    A = np.asarray(lin02.A).copy()
    A[np.ix_([0, 2], [1, 3])] = 0.0
    A[np.ix_([1], [0, 2])] = 0.0
    B = np.asarray(lin02.B).copy()
    B[1] = 0.0
    lin = lin02._replace(A=jnp.asarray(A), B=jnp.asarray(B))
    a = A[np.ix_([0, 2], [0, 2])]
    b = B[[0, 2], 0]
    poles = np.linalg.eigvals(a)
    T1, T2 = np.sort(-1.0 / poles.real)[::-1]
    K = -np.linalg.solve(a, b)[1]
    # zero: r/delta = (b_r s + (a_rv b_v - a_vv b_r)) / den
    T3 = b[1] / (a[1, 0] * b[0] - a[0, 0] * b[1])
    nm = linear.nomoto(lin)
    assert nm.rms_second < 1e-6
    np.testing.assert_allclose([nm.K2, nm.T1, nm.T2, nm.T3], [K, T1, T2, T3], rtol=1e-4)
    assert nm.T_equivalent == pytest.approx(T1 + T2 - T3, rel=1e-8)


@pytest.mark.slow
def test_nomoto_fit_to_sr108(lin02):
    nm = linear.nomoto(lin02)
    assert nm.K1 == pytest.approx(nm.K_dc, rel=0.03)
    assert nm.K2 == pytest.approx(nm.K_dc, rel=0.01)
    assert nm.rms_second < nm.rms_first < 0.05
    assert nm.T == pytest.approx(nm.T_equivalent, rel=0.15)
    # README: Nomoto K = 0.1226 1/s, T = 67.3 s (to the digits printed)
    assert nm.K1 == pytest.approx(0.1226, abs=5e-5)
    assert nm.T == pytest.approx(67.3, abs=0.05)


def test_linear_ship_is_a_ship_whose_jacobian_is_A(sr108, lin02, turn10):
    for lin in (lin02, linear.linearize(sr108, turn10)):
        lship = linear.linear_ship(lin, sr108)
        assert isinstance(lship, jaxship.Ship)
        again = linear.linearize(lship, lin.operating_point)
        np.testing.assert_allclose(np.asarray(again.A), np.asarray(lin.A), rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(np.asarray(again.B), np.asarray(lin.B), rtol=1e-13, atol=1e-16)


def test_linear_simulation_through_simulate_is_exact_for_the_linear_states(sr108, lin02, op02):
    lship = linear.linear_ship(lin02, sr108)
    x0 = op02.state._replace(v=jnp.asarray(0.2), p=jnp.asarray(0.01))
    traj = jaxship.simulate(lship, x0, op02.control, dt=0.2, steps=500)
    A = np.asarray(lin02.A)[:4, :4]
    z0 = np.array([0.2, 0.01, 0.0, 0.0])
    z = np.asarray(jax.scipy.linalg.expm(jnp.asarray(A) * 100.0)) @ z0
    got = np.array([float(traj.v[-1]), float(traj.p[-1]), float(traj.r[-1]), float(traj.phi[-1])])
    np.testing.assert_allclose(got, z, rtol=1e-5, atol=1e-10)  # RK4 truncation at dt = 0.2 s
    assert float(traj.u[-1]) == float(op02.state.u)  # surge held


@pytest.mark.slow
def test_linear_and_nonlinear_agree_for_small_rudder_and_part_for_large(sr108, lin02, op02):
    from jaxship import manoeuvres

    lship = linear.linear_ship(lin02, sr108)
    kw = dict(rudder_deg=jnp.array([0.5, 20.0]), x0=op02.state, n=float(op02.state.n), dt=0.5, duration=150.0)
    nl = manoeuvres.turning(sr108, **kw)
    li = manoeuvres.turning(lship, **kw)
    err = np.sqrt(np.mean((np.asarray(li.r) - np.asarray(nl.r)) ** 2, axis=-1)) / np.sqrt(
        np.mean(np.asarray(nl.r) ** 2, axis=-1))
    assert err[0] < 0.03
    assert err[1] > 0.5


@pytest.mark.slow
def test_traces_under_jit_vmap_and_grad(sr108, lin02):
    @jax.jit
    def A_at(froude):
        return linear.linearize(sr108, linear.straight_running(sr108, froude=froude)).A

    A = jax.vmap(A_at)(jnp.array([0.2, 0.3]))
    assert A.shape == (2, 5, 5)
    np.testing.assert_allclose(np.asarray(A[0]), np.asarray(lin02.A), rtol=1e-12, atol=1e-16)
    op = lin02.operating_point

    def roll_damping_entry(K_p, method):
        return linear.linearize(sr108.replace(K_p=K_p), op, method).A[1, 1]

    g_j = jax.grad(roll_damping_entry)(sr108.params["K_p"], "jacobian")
    g_a = jax.grad(roll_damping_entry)(sr108.params["K_p"], "analytic")
    assert float(g_j) == pytest.approx(float(g_a), rel=1e-12)
    assert float(g_j) > 0  # more negative K_p, more negative p_dot / p


@pytest.mark.slow
def test_float32_close_to_float64(sr108, lin02):
    with jax.enable_x64(False):
        ship32 = jaxship.load_ship("sr108")
        op = linear.straight_running(ship32, froude=0.2)
        A32 = np.asarray(linear.linearize(ship32, op).A)
        assert A32.dtype == np.float32
    A64 = np.asarray(lin02.A)
    scale = np.abs(A64).max(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    assert np.max(np.abs(A32 - A64) / scale) < 1e-4


def test_bad_requests_name_the_problem(sr108, op02):
    with pytest.raises(ValueError, match="unknown linearisation method"):
        linear.linearize(sr108, op02, "magic")
    with pytest.raises(ValueError, match="exactly one"):
        linear.straight_running(sr108, n=80.0, froude=0.2)
    with pytest.raises(ValueError, match="unknown output"):
        linear.transfer_function(linear.linearize(sr108, op02), "yaw")


def test_the_package_keeps_every_name_of_the_old_module():
    names = ("OperatingPoint", "Linearization", "STATES", "STATE_UNITS", "INPUT", "operating_point",
             "straight_running", "equilibrium", "residual", "steady_turn", "linearize", "prime_to_si",
             "analytic_prime", "son_nomoto_rudder_derivatives", "eigenvalues", "RollMode", "roll_mode",
             "TransferFunction", "transfer_function", "frequency_response", "step_response", "Nomoto", "nomoto",
             "linear_ship")
    assert [n for n in names if not hasattr(linear, n)] == []
    assert linear.son_nomoto_rudder_derivatives is son_nomoto.rudder_derivatives
    assert jaxship.linearize is linear.linearize


@pytest.mark.slow
def test_cli_linearize_prints_the_control_quantities(capsys, lin02):
    """The printed A, B, eigenvalues and roll mode are those of linearize() at Fn 0.2."""
    import re

    from jaxship.cli import main

    assert main(["linearize", "sr108", "--froude", "0.2"]) == 0
    out = capsys.readouterr().out
    for text in ("A =", "eigenvalues", "roll mode: omega_n", "Nomoto 1st order", "non-minimum phase"):
        assert text in out
    gains = [line for line in out.splitlines() if "steady gain" in line]   # units, not "- per rad"
    assert "(rad/s)/rad" in gains[0] and "rad/rad" in gains[1] and not any("per rad" in g for g in gains), gains
    a_block = out.split("A =\n", 1)[1].split("B^T", 1)[0]
    A_printed = np.array([[float(v) for v in row.strip(" []").split()] for row in a_block.strip().splitlines()])
    np.testing.assert_allclose(A_printed, np.asarray(lin02.A), rtol=1e-6, atol=1e-12)   # 7 digits printed
    b_block = out.split("B^T =\n", 1)[1].split("eigenvalues", 1)[0]
    B_printed = np.array([float(v) for v in b_block.replace("[", " ").replace("]", " ").split()])
    np.testing.assert_allclose(B_printed, np.asarray(lin02.B)[:, 0], rtol=1e-5, atol=1e-6)  # %g, 6 digits
    ev_block = out.split("eigenvalues [1/s]:\n", 1)[1].split("stable", 1)[0]
    printed = [complex(line.replace(" ", "")) for line in ev_block.strip().splitlines()]
    ev = [complex(z) for z in linear.eigenvalues(lin02)]
    printed = sorted(printed, key=lambda z: (round(z.real, 6), z.imag))
    ev = sorted(ev, key=lambda z: (round(z.real, 6), z.imag))
    np.testing.assert_allclose(printed, ev, rtol=0, atol=1e-6)
    rm = linear.roll_mode(lin02)
    w, zeta = map(float, re.search(r"omega_n = ([\d.]+) rad/s, damping ratio zeta = ([\d.]+)", out).groups())
    assert w == pytest.approx(rm.natural_frequency, abs=1e-5)
    assert zeta == pytest.approx(rm.damping_ratio, abs=1e-5)


def test_the_old_method_name_seed_warns_and_gives_the_printed_form(sr108, op02):
    """'seed' (the paper, in the old naming) still works, warns, and is exactly method='printed'."""
    with pytest.warns(DeprecationWarning, match="method='printed'"):
        old = linear.linearize(sr108, op02, "seed")
    new = linear.linearize(sr108, op02, "printed")
    np.testing.assert_allclose(np.asarray(old.A), np.asarray(new.A), rtol=1e-15, atol=0)
