"""The LM step with each log's nuisance parameters eliminated (Schur complement
of the block-arrow normal matrix) and bounds kept by an active set
(identification.fit._block_solve, _bounded_step, _nuisance_blocks), and the
iteration cap and stopping rule that let a converging fit finish."""

import importlib

import numpy as np

from identification.workflow import Options

fit_mod = importlib.import_module("identification.fit")   # the module (identification.fit is also the function)


def _arrow(rng, n_coef=4, sizes=(3, 2, 5)):
    """A random SPD block-arrow matrix: coefficients coupled to everything, each
    log's nuisance block coupled only to itself and the coefficients."""
    n = n_coef + sum(sizes)
    rows = []
    k, blocks = n_coef, []
    for s in sizes:
        J = np.zeros((40, n))
        J[:, :n_coef] = rng.normal(size=(40, n_coef))
        J[:, k: k + s] = rng.normal(size=(40, s)) * rng.uniform(0.1, 30.0, s)   # very different units
        rows.append(J)
        blocks.append(np.arange(k, k + s))
        k += s
    J = np.concatenate(rows)
    return J.T @ J, blocks


def test_schur_elimination_solves_the_same_system_as_the_dense_solve():
    # catches: a wrong Schur complement (sign, a block's coupling left out, the back-substitution of
    # the nuisance parameters), also with some parameters fixed by the active set
    rng = np.random.default_rng(0)
    H, blocks = _arrow(rng)
    b = rng.normal(size=len(H))
    free = np.ones(len(H), dtype=bool)
    np.testing.assert_allclose(fit_mod._block_solve(H, b, free, blocks), np.linalg.solve(H, b), rtol=1e-9,
                               atol=1e-12)
    free[[1, 5, 9]] = False
    x = fit_mod._block_solve(H, b, free, blocks)
    F = np.flatnonzero(free)
    np.testing.assert_allclose(x[F], np.linalg.solve(H[np.ix_(F, F)], b[F]), rtol=1e-9, atol=1e-12)
    assert np.all(x[~free] == 0.0)


def test_block_structure_is_checked_before_it_is_used():
    # catches: eliminating blocks that are coupled to each other (the Schur step would then be wrong)
    rng = np.random.default_rng(1)
    H, blocks = _arrow(rng)

    class P:
        def local_nuisance(self):
            return blocks

    assert fit_mod._nuisance_blocks(P(), H) is not None
    H2 = H.copy()
    H2[blocks[0][0], blocks[1][0]] = H2[blocks[1][0], blocks[0][0]] = 1e-3
    assert fit_mod._nuisance_blocks(P(), H2) is None


def test_bounded_step_puts_a_crossing_parameter_on_its_bound_and_resolves_the_rest():
    # catches: clipping the unconstrained step (the old projection): the coupled parameters' steps are
    # then those of a move the bounded one cannot make, and the quadratic model is not minimised
    rng = np.random.default_rng(2)
    H, blocks = _arrow(rng)
    g = rng.normal(size=len(H)) * 10
    z = np.zeros(len(H))
    free_step = -np.linalg.solve(H, g)
    j = int(np.argmax(np.abs(free_step[4:]))) + 4           # a nuisance parameter with a big move
    lo, hi = np.full(len(H), -np.inf), np.full(len(H), np.inf)
    if free_step[j] > 0:
        hi[j] = 0.2 * free_step[j]
    else:
        lo[j] = 0.2 * free_step[j]
    held = np.zeros(len(H), dtype=bool)
    dz = fit_mod._bounded_step(H, g, z, lo, hi, held, blocks)
    assert np.all(z + dz >= lo) and np.all(z + dz <= hi)
    np.testing.assert_allclose(dz[j], 0.2 * free_step[j])
    # the others minimise the quadratic with dz[j] fixed there
    F = np.flatnonzero(np.arange(len(H)) != j)
    want = -np.linalg.solve(H[np.ix_(F, F)], g[F] + H[F, j] * dz[j])
    np.testing.assert_allclose(dz[F], want, rtol=1e-8, atol=1e-12)
    q = lambda d: g @ d + 0.5 * d @ H @ d  # noqa: E731
    clipped = np.clip(free_step, lo, hi)
    assert q(dz) < q(clipped)


def test_iteration_cap_is_a_safety_net_not_the_stopping_rule():
    # catches: a default cap (100 before) that cuts a converging fit off, in the API and the workflow
    assert fit_mod.MAX_ITER >= 400
    assert Options().max_iter == fit_mod.MAX_ITER
    import inspect
    assert inspect.signature(fit_mod.fit).parameters["max_iter"].default == fit_mod.MAX_ITER


def test_measured_rudder_benchmark_exports_what_the_importer_reads_back(tmp_path):
    # catches: a unit or sign slip in benchmarks/measured_rudder_fit.py's logger export (ROT in
    # deg/min, SOG/COG over ground, compass heading, lat/lon): the imported log must give back the
    # generator's (MSS container.m) states within the export's noise
    import math

    from benchmarks import measured_rudder_fit as bench
    from identification.trials.importer import import_log

    container = bench._container()
    x0 = bench.approach(container, steps=100)   # not settled: enough for a round trip
    states = bench.simulate(container, x0, 20.0, bench.scheduled([(3.33, math.radians(10.0))]), settle_s=0.0)
    raw = tmp_path / "raw.csv"
    raw.write_text(bench.logger_rows(states, np.random.default_rng(0)))
    (tmp_path / "map.toml").write_text(bench.MAP)
    log, _ = import_log(raw, tmp_path / "map.toml")
    assert "delta_c" not in log.columns and "p" not in log.columns
    u, v, r, x, y, psi, p, phi, delta, n = states.T
    for name, truth, tol in (("u", u, 0.1), ("v", v, 0.1), ("r", r, math.radians(0.05)), ("x", x - x[0], 5.0),
                             ("y", y - y[0], 5.0), ("psi", psi, math.radians(0.5)), ("phi", phi, math.radians(0.1)),
                             ("delta", delta, math.radians(0.5)), ("n", n, 0.5)):
        np.testing.assert_allclose(log.columns[name], truth, atol=tol, err_msg=name)
    assert np.ptp(r) > math.radians(0.1)        # the turn shows: a sign or unit slip would not pass above
