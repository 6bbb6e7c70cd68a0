"""Monte-Carlo with bad input and faults: a keyed manifest (coefficients,
initial state, controls, dt, method, versions), atomic files, short or broken
chunk files recomputed, non-finite samples reported, bad counts refused."""

import json
import math
import warnings

import numpy as np
import pytest

import jaxship
from jaxship import cli
from jaxship import montecarlo as mc

STEPS, DT = 6, 0.5
CTRL = jaxship.Control(0.3, 80.0)


def _sampler(ship, u0=8.0, seed=7):
    return mc.Sampler(ship, ship.initial_state(u=u0, n=80.0), params={"N_r": mc.Gaussian(0.1)}, seed=seed)


FN = mc.final_state_metric(CTRL, dt=DT, steps=STEPS)


@pytest.fixture(scope="module")
def reference(sr108, tmp_path_factory):
    """One run of 10 samples in 3 chunks, kept on disk (the folder is copied by the tests that damage it)."""
    folder = tmp_path_factory.mktemp("mc_ref")
    res = mc.run(FN, _sampler(sr108), n=10, chunk_size=4, out_dir=folder)
    return folder, res


def _copy(folder, tmp_path):
    import shutil

    dst = tmp_path / "run"
    shutil.copytree(folder, dst)
    return dst


def test_manifest_is_keyed_on_coefficients_initial_state_and_function(sr108, reference, tmp_path):
    folder, _ = reference
    run = _copy(folder, tmp_path)
    manifest = json.loads((run / "manifest.json").read_text())
    assert len(manifest["key"]) == 64 and manifest["versions"]["jax"]
    assert manifest["sampler"]["ship"]["params"]["N_v"] == float(sr108.params["N_v"]).hex()
    assert not list(run.glob(".*tmp*"))                    # no temporary file left behind
    edited = sr108.replace(N_v=float(sr108.params["N_v"]) * (1 + 1e-15))   # an edited ship file, same name
    with pytest.raises(ValueError, match=r"sampler.*ship\.params\.N_v"):
        mc.run(FN, _sampler(edited), n=10, chunk_size=4, out_dir=run)
    with pytest.raises(ValueError, match=r"sampler.*x0\.u"):
        mc.run(FN, _sampler(sr108, u0=12.0), n=10, chunk_size=4, out_dir=run)   # --u0 12
    for other, where in ((mc.final_state_metric(CTRL, dt=0.25, steps=STEPS), "function.dt"),
                         (mc.final_state_metric(CTRL, dt=DT, steps=STEPS, method="euler"), "function.method"),
                         (mc.final_state_metric(jaxship.Control(0.31, 80.0), dt=DT, steps=STEPS),
                          "function.controls.delta_c")):
        with pytest.raises(ValueError, match=where.replace(".", r"\.")), warnings.catch_warnings():
            warnings.simplefilter("ignore", jaxship.errors.StabilityWarning)   # euler at 0.5 s is (rightly) warned of
            mc.run(other, _sampler(sr108), n=10, chunk_size=4, out_dir=run)
    with pytest.raises(ValueError, match=r"sampler.*seed"):
        mc.run(FN, _sampler(sr108, seed=8), n=10, chunk_size=4, out_dir=run)
    again = mc.run(FN, _sampler(sr108), n=10, chunk_size=4, out_dir=run)
    assert again.computed == [] and again.key == manifest["key"]


def test_a_truncated_manifest_is_a_clear_error(sr108, reference, tmp_path):
    run = _copy(reference[0], tmp_path)
    text = (run / "manifest.json").read_text()
    (run / "manifest.json").write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match="manifest.json: not a readable Monte-Carlo manifest"):
        mc.run(FN, _sampler(sr108), n=10, chunk_size=4, out_dir=run)


@pytest.mark.parametrize("damage", ["truncated", "short", "empty", "pickled", "foreign"])
def test_a_damaged_chunk_is_computed_again(sr108, reference, tmp_path, damage):
    folder, ref = reference
    run = _copy(folder, tmp_path)
    path = run / "chunk_000001.npz"
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) * 2 // 3])
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        if damage == "short":                      # the 16,010-of-20,000-rows case: fewer rows, same key
            arrays = {k: (v[:3] if v.ndim else v) for k, v in arrays.items()}
            arrays["meta:count"] = np.array(3)
        elif damage == "pickled":
            arrays["out:0"] = np.array([object()] * 4, dtype=object)
        else:
            arrays["meta:key"] = np.array("0" * 64)
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    with pytest.warns(UserWarning, match=r"chunk_000001\.npz: .*computing that chunk again"):
        res = mc.run(FN, _sampler(sr108), n=10, chunk_size=4, out_dir=run)
    assert res.computed == [1] and res.recomputed == [1]
    for a, b in zip(res.outputs, ref.outputs):
        np.testing.assert_array_equal(a, b)
    assert len(res.outputs.psi) == 10


def test_bad_sample_counts_are_refused(sr108, tmp_path, capsys):
    for n, chunk in ((0, 4), (-3, 4), (10, 0), (10, -1)):
        with pytest.raises(ValueError, match="positive whole number"):
            mc.run(FN, _sampler(sr108), n=n, chunk_size=chunk)
        rc = cli.main(["montecarlo", "sr108", "--n", str(n), "--chunk", str(chunk), "--out", str(tmp_path / "x.csv")])
        err = capsys.readouterr().err
        assert rc == 2 and ("--n must be" in err or "--chunk must be" in err), err
    assert not (tmp_path / "x.csv").exists()


def test_default_csv_never_replaces_a_file_the_user_did_not_name(tmp_path, monkeypatch, capsys):
    # without --out or --out-dir no CSV is written at all (docs/montecarlo.md), so a file there is untouched
    monkeypatch.chdir(tmp_path)
    (tmp_path / "montecarlo.csv").write_text("someone's results\n")
    rc = cli.main(["montecarlo", "sr108", "--n", "2", "--chunk", "2", "--duration", "1", "--dt", "0.5"])
    out = capsys.readouterr().out
    assert rc == 0 and "no CSV written" in out, out
    assert (tmp_path / "montecarlo.csv").read_text() == "someone's results\n"


@pytest.mark.slow
def test_out_defaults_into_out_dir_and_nonfinite_samples_fail_loudly(tmp_path, capsys):
    """N_r = gauss:3 (the probe's case) makes some rollouts blow up: they are counted, named, and the
    exit status is 4; with --allow-nonfinite it is 0. The CSV goes into --out-dir."""
    args = ["montecarlo", "sr108", "--n", "24", "--chunk", "12", "--perturb", "N_r=gauss:3", "--rudder", "35",
            "--duration", "200", "--dt", "0.5", "--seed", "1"]
    rc = cli.main(args + ["--out-dir", str(tmp_path / "run")])
    out, err = capsys.readouterr()
    cols, _ = jaxship.csvio.read_columns(tmp_path / "run" / "montecarlo.csv")
    bad = ~np.isfinite(cols["final_psi"])
    assert bad.sum() > 0, "the case no longer makes non-finite samples; pick a wider one"
    assert rc == 4
    assert f"{int(bad.sum())} of 24 samples are not finite" in err and "param:N_r" in err
    assert "most likely driver: param:N_r" in err
    assert "nan" not in out.lower()
    first = np.flatnonzero(bad)[:3].tolist()
    assert "samples " + ", ".join(str(i) for i in first) in err
    rc = cli.main(args + ["--out-dir", str(tmp_path / "run"), "--allow-nonfinite"])
    assert rc == 0 and "0 of 2 chunks computed" in capsys.readouterr().out
