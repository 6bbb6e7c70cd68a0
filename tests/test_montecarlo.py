"""jaxship.montecarlo: seeded sampling, chunked evaluation, resume after interruption."""

import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import montecarlo as mc
from tests.helpers import ONE_SHIP_PER_MODEL, SHIPS

STEPS = 50
CTRL = jaxship.Control(0.3, 80.0)


@pytest.fixture(scope="module")
def sampler(sr108):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    return mc.Sampler(sr108, x0, params={"N_r": mc.Gaussian(0.1), "Y_v": mc.Uniform(0.2)},
                      state={"u": mc.Gaussian(0.3, relative=False)}, seed=7)


FN = mc.final_state_metric(CTRL, dt=0.1, steps=STEPS)


@pytest.fixture(scope="module")
def straight(sampler):
    return mc.run(FN, sampler, n=250, chunk_size=100)


def test_samples_have_the_asked_distribution(sampler, sr108):
    d = sampler.draw(0, 4000)
    rel = d["param:N_r"] / sr108.params["N_r"] - 1.0
    assert abs(np.mean(rel)) < 0.01 and abs(np.std(rel) - 0.1) < 0.01
    rel = d["param:Y_v"] / sr108.params["Y_v"] - 1.0
    assert -0.2 <= rel.min() < -0.19 and 0.19 < rel.max() <= 0.2
    assert abs(np.std(rel) - 0.2 / np.sqrt(3)) < 0.01
    assert abs(np.mean(d["state:u"]) - 8.0) < 0.03 and abs(np.std(d["state:u"]) - 0.3) < 0.02
    assert abs(np.corrcoef(d["param:N_r"], d["param:Y_v"])[0, 1]) < 0.05


@pytest.mark.slow
def test_samples_do_not_depend_on_chunking(sampler, straight):
    other = mc.run(FN, sampler, n=250, chunk_size=250)
    for k in sampler.names:
        np.testing.assert_array_equal(other.samples[k], straight.samples[k])
    np.testing.assert_allclose(other.outputs.psi, straight.outputs.psi, rtol=1e-13)
    assert len(straight.outputs.psi) == 250 and straight.n_chunks == 3


def test_each_output_is_the_readable_rollout_of_its_sample(sampler, straight):
    for i in (0, 123, 249):
        ship, x0 = sampler.apply({k: v[i] for k, v in straight.samples.items()})
        ref = jaxship.simulate(ship, x0, CTRL, 0.1, STEPS)
        assert abs(float(ref.psi[-1]) - straight.outputs.psi[i]) < 1e-10 * abs(float(ref.psi[-1]))
        assert abs(float(ref.u[-1]) - straight.outputs.u[i]) < 1e-10 * abs(float(ref.u[-1]))


@pytest.mark.slow
def test_interrupted_run_resumes_without_redoing_chunks(sampler, straight, tmp_path):
    class Interrupt(Exception):
        pass

    seen = []

    def stop_after_two(index, outputs):
        seen.append(index)
        if len(seen) == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        mc.run(FN, sampler, n=250, chunk_size=100, out_dir=tmp_path, on_chunk=stop_after_two)
    assert sorted(p.name for p in tmp_path.glob("chunk_*.npz")) == ["chunk_000000.npz", "chunk_000001.npz"]
    stamp = os.path.getmtime(tmp_path / "chunk_000000.npz")
    resumed = mc.run(FN, sampler, n=250, chunk_size=100, out_dir=tmp_path)
    assert resumed.computed == [2]
    assert os.path.getmtime(tmp_path / "chunk_000000.npz") == stamp
    for k in sampler.names:
        np.testing.assert_array_equal(resumed.samples[k], straight.samples[k])
    for a, b in zip(resumed.outputs, straight.outputs):
        np.testing.assert_array_equal(a, b)
    again = mc.run(FN, sampler, n=250, chunk_size=100, out_dir=tmp_path)
    assert again.computed == []


def test_max_chunks_limits_the_work_and_manifest_guards_settings(sampler, tmp_path):
    part = mc.run(FN, sampler, n=250, chunk_size=100, out_dir=tmp_path, max_chunks=1)
    assert part.computed == [0] and len(part.outputs.psi) == 100
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["n"] == 250 and manifest["chunk_size"] == 100 and manifest["sampler"]["seed"] == 7
    other_seed = mc.Sampler(sampler.ship, sampler.x0, params=sampler.params, state=sampler.state, seed=8)
    with pytest.raises(ValueError, match="sampler"):
        mc.run(FN, other_seed, n=250, chunk_size=100, out_dir=tmp_path)
    with pytest.raises(ValueError, match="chunk_size"):
        mc.run(FN, sampler, n=250, chunk_size=50, out_dir=tmp_path)


def test_bad_names_are_named(sr108):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    with pytest.raises(KeyError, match="N_rr"):
        mc.Sampler(sr108, x0, params={"N_rr": mc.Gaussian(0.1)})
    with pytest.raises(KeyError, match="speed"):
        mc.Sampler(sr108, x0, state={"speed": mc.Gaussian(0.1)})
    with pytest.raises(TypeError, match="N_r"):
        mc.Sampler(sr108, x0, params={"N_r": 0.1})


@pytest.mark.slow
def test_sharded_over_two_devices_matches_one(tmp_path):
    """Run in a child process: the device count must be set before jax starts."""
    script = textwrap.dedent("""
        import os
        os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2"
        import jax, numpy as np
        jax.config.update("jax_enable_x64", True)
        import jaxship
        from jaxship import montecarlo as mc
        assert len(jax.local_devices()) == 2
        ship = jaxship.load_ship("sr108")
        s = mc.Sampler(ship, ship.initial_state(u=8.0, n=80.0), params={"N_r": mc.Gaussian(0.1)}, seed=3)
        fn = mc.final_state_metric(jaxship.Control(0.3, 80.0), steps=30)
        a = mc.run(fn, s, n=101, chunk_size=51, devices=2)   # chunk rounded up to 52, last chunk padded
        b = mc.run(fn, s, n=101, chunk_size=51, devices=1)
        np.testing.assert_allclose(a.outputs.psi, b.outputs.psi, rtol=1e-13)
        assert len(a.outputs.psi) == 101
        print("OK")
    """)
    env = dict(os.environ)
    env["JAX_PLATFORMS"] = "cpu"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.returncode == 0 and "OK" in out.stdout, out.stderr[-2000:]


@pytest.mark.slow
def test_cli_writes_samples_and_final_states(tmp_path, capsys):
    from jaxship import cli

    out = tmp_path / "mc.csv"
    rc = cli.main(["montecarlo", "sr108", "--n", "12", "--perturb", "N_r=gauss:0.1", "--duration", "1",
                   "--u0", "8", "--rpm", "80", "--rudder", "10", "--dt", "0.1",
                   "--chunk", "5", "--out", str(out), "--out-dir", str(tmp_path / "run")])
    assert rc == 0
    rows = out.read_text().splitlines()
    assert rows[0].startswith("param:N_r [-],final_u [m/s]") and len(rows) == 13
    assert "3 of 3 chunks" in capsys.readouterr().out
    # each row is its own sample's rollout: the final state of a single run with that N_r
    from jaxship import csvio

    cols, _units = csvio.read_columns(out)
    ship = jaxship.load_ship("sr108")
    assert len(set(cols["param:N_r"])) == 12   # twelve different draws
    for i in (0, 11):
        one = jaxship.simulate(ship.replace(N_r=cols["param:N_r"][i]), ship.initial_state(u=8.0, n=80.0),
                               jaxship.Control(np.deg2rad(10.0), 80.0), 0.1, 10, save="final")
        for field in ("u", "v", "r", "psi", "phi"):
            np.testing.assert_allclose(cols[f"final_{field}"][i], getattr(one, field), rtol=1e-5, atol=1e-9,
                                       err_msg=f"row {i}, final_{field}")
    rc = cli.main(["montecarlo", "sr108", "--n", "12", "--perturb", "N_r=normal:0.1", "--out", str(out)])
    assert rc == 2 and "KIND must be gauss or uniform" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", ONE_SHIP_PER_MODEL)
def test_every_ship_runs_through_montecarlo_and_the_cli(ship_name, tmp_path, capsys):
    """For every built-in ship (and a linear ship): each Monte-Carlo output is that sample's own rollout,
    and for the built-in ships `jaxship montecarlo SHIP --n 256` runs and writes 256 rows."""
    from jaxship import cli, csvio
    from tests.helpers import approach, ship_by_name

    ship = ship_by_name(ship_name)
    u0, rpm = approach(ship)
    x0 = ship.initial_state(u=u0, n=rpm)
    key = next(k for k in ("N_r", "A_r_r") if k in ship.params)
    sampler = mc.Sampler(ship, x0, params={key: mc.Gaussian(0.1)}, seed=3)
    fn = mc.final_state_metric(jaxship.Control(0.2, rpm), dt=0.5, steps=40)
    res = mc.run(fn, sampler, n=6, chunk_size=4)
    for i in (0, 5):
        one = jaxship.simulate(ship.replace(**{key: res.samples[f"param:{key}"][i]}), x0,
                               jaxship.Control(0.2, rpm), 0.5, 40, backend="readable", save="final")
        np.testing.assert_allclose(res.outputs.psi[i], one.psi, rtol=1e-10)
    assert np.std(res.outputs.psi) > 0   # the perturbation does move the heading
    if ship_name not in jaxship.builtin_ships():
        return
    out = tmp_path / "mc.csv"
    assert cli.main(["montecarlo", ship_name, "--n", "256", "--chunk", "128", "--perturb", f"{key}=gauss:0.05",
                     "--u0", str(u0), "--rpm", str(rpm), "--duration", "30", "--dt", "0.5", "--out", str(out)]) == 0
    cols, _units = csvio.read_columns(out)
    assert len(cols["final_psi"]) == 256 and np.all(np.isfinite(cols["final_psi"]))
