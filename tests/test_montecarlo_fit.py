"""Monte-Carlo from a fit: FitSampler against the report's covariance, the
manoeuvre functions against single runs, bands and IMO probabilities against
plain NumPy counts."""

import json

import numpy as np
import pytest

import jaxship
from jaxship import manoeuvres as M
from jaxship import montecarlo as mc
from jaxship.manoeuvres import imo as imo_rules

NAMES = ["N_r", "N_v", "Y_v"]


def _report(ship, corr=((1.0, 0.9, 0.3), (0.9, 1.0, 0.2), (0.3, 0.2, 1.0)), rel_se=(0.05, 0.04, 0.02),
            with_covariance=True):
    est = {n: float(ship.params[n]) * 1.01 for n in NAMES}
    se = np.array([abs(est[n]) * r for n, r in zip(NAMES, rel_se)])
    C = np.asarray(corr)
    rep = {"ship": ship.name, "coefficients": {n: {"estimate": est[n], "se": float(s)} for n, s in zip(NAMES, se)},
           "identifiability": {"correlation": {"names": NAMES, "matrix": C.tolist()}}}
    if with_covariance:
        rep["names"] = NAMES
        rep["covariance"] = (C * np.outer(se, se)).tolist()
    return rep, est, C * np.outer(se, se)


def test_fit_samples_have_the_reports_mean_and_covariance(sr108, tmp_path):
    rep, est, cov = _report(sr108)
    path = tmp_path / "report.json"
    path.write_text(json.dumps(rep))
    s = mc.FitSampler(sr108, sr108.initial_state(u=8.0, n=80.0), path, seed=1)
    assert s.source == "normal" and s.fit_names == NAMES
    assert all(float(s.ship.params[n]) == est[n] for n in NAMES)       # the nominal ship is the fitted one
    d = s.draw(0, 8000)
    X = np.stack([d[f"param:{n}"] for n in NAMES], axis=1)
    sd = np.sqrt(np.diag(cov))
    # mean within 4 standard errors of the mean; covariance within 5% of each sd product (n = 8000: ~1.6%)
    assert np.all(np.abs(X.mean(axis=0) - np.array([est[n] for n in NAMES])) < 4 * sd / np.sqrt(len(X)))
    np.testing.assert_allclose(np.cov(X.T), cov, atol=0.05 * np.outer(sd, sd).max(), rtol=0.05)
    np.testing.assert_allclose(s.covariance(), cov, rtol=1e-12)
    # the same draws from the older report form (se + correlation, no covariance), to rounding
    old, _, _ = _report(sr108, with_covariance=False)
    d_old = mc.FitSampler(sr108, s.x0, old, seed=1).draw(0, 50)
    for n in NAMES:
        np.testing.assert_allclose(d_old[f"param:{n}"], d[f"param:{n}"][:50], rtol=1e-12)


def test_fit_sampler_freeze_bootstrap_and_errors(sr108, tmp_path):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    rep, est, cov = _report(sr108)
    frozen = mc.FitSampler(sr108, x0, rep, freeze=["N_v"])
    assert frozen.fit_names == ["N_r", "Y_v"] and float(frozen.ship.params["N_v"]) == est["N_v"]
    np.testing.assert_allclose(frozen.covariance(), cov[np.ix_([0, 2], [0, 2])], rtol=1e-12)
    rows = np.array([[est[n] * (1 + 0.01 * k) for n in NAMES] for k in range(5)])
    boot = dict(rep, bootstrap={"names": NAMES, "estimates": rows.tolist()})
    b = mc.FitSampler(sr108, x0, boot, seed=0)
    assert b.source == "bootstrap"
    d = b.draw(0, 200)
    got = np.stack([d[f"param:{n}"] for n in NAMES], axis=1)
    assert all(any(np.array_equal(g, r) for r in rows) for g in got)       # every sample is a bootstrap row
    assert len({tuple(g) for g in got}) == 5
    with pytest.raises(KeyError, match="N_q"):
        mc.FitSampler(sr108, x0, rep, freeze=["N_q"])
    bad = json.loads(json.dumps(rep))
    bad["covariance"][1][1] = float("nan")
    with pytest.raises(ValueError, match="N_v"):
        mc.FitSampler(sr108, x0, bad)
    with pytest.raises(ValueError, match="coefficients.N_r.se"):
        mc.FitSampler(sr108, x0, {"coefficients": {"N_r": {"estimate": 1.0, "se": "x"}}})
    with pytest.raises(ValueError, match="cannot read"):
        mc.FitSampler(sr108, x0, tmp_path / "missing.json")
    (tmp_path / "broken.json").write_text('{"coefficients": ')
    with pytest.raises(ValueError, match="not a JSON fit report"):
        mc.FitSampler(sr108, x0, tmp_path / "broken.json")
    with pytest.raises(ValueError, match="bootstrap"):
        mc.FitSampler(sr108, x0, rep, source="bootstrap")


def test_bands_probabilities_and_nonfinite_report_match_numpy():
    rng = np.random.default_rng(0)
    a = rng.normal(size=1001)
    a[[3, 50]] = np.nan
    b = mc.bands(a)
    assert b["n_finite"] == 999 and b["n_nonfinite"] == 2
    assert b["percentiles"]["p2.5"] == np.percentile(a[np.isfinite(a)], 2.5)
    assert b["percentiles"]["p50"] == np.median(a[np.isfinite(a)])
    measured = np.array([1.0, 2.0, np.nan, 4.0, 5.0])
    limit = np.array([4.5, 4.5, 4.5, 3.0, 6.0])
    (row,) = mc.imo_probabilities({"c": {"measured": measured, "limit": limit}})
    assert (row["p_pass"], row["p_fail"], row["p_not_evaluated"]) == (0.6, 0.2, 0.2)
    assert row["se"] == pytest.approx(np.sqrt(0.6 * 0.4 / 5)) and row["limit_varies"]
    # NaN samples: counted, listed, and the drawn value that drove them named
    draws = {"param:N_r": rng.normal(size=200), "param:Y_v": rng.normal(size=200)}
    mask = draws["param:N_r"] > 1.0
    rep = mc.nonfinite_report(mask, draws)
    assert rep["n_nonfinite"] == int(mask.sum()) and rep["driver"] == "param:N_r"
    assert rep["indices"] == np.flatnonzero(mask)[:10].tolist()


# ----- manoeuvres inside the chunk, against single runs ---------------------------------------

DT, DURATION = 1.0, 360.0


@pytest.fixture(scope="module")
def turning_run(sr108, tmp_path_factory):
    """The CLI's run (--out-dir), then the API's: the same key, so the API loads the CLI's chunks."""
    from jaxship import cli

    tmp = tmp_path_factory.mktemp("mc_fit")
    rep, _, _ = _report(sr108)
    (tmp / "report.json").write_text(json.dumps(rep))
    import contextlib
    import io

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        rc = cli.main(["montecarlo", "--from-fit", str(tmp / "report.json"), "--manoeuvre", "turning", "--rudder",
                       "35", "--n", "6", "--chunk", "3", "--dt", str(DT), "--duration", str(DURATION),
                       "--track-points", "37", "--seed", "4", "--out-dir", str(tmp / "run"),
                       "--json", str(tmp / "mc.json"), "--plot", str(tmp / "mc")])
    s = mc.FitSampler(sr108, sr108.initial_state(u=8.0, n=80.0), rep, seed=4)
    fn = mc.manoeuvre_metric("turning", sr108, rudder=35.0, rpm=80.0, dt=DT, duration=DURATION, track_points=37)
    res = mc.run(fn, s, n=6, chunk_size=3, out_dir=tmp / "run", label="manoeuvre turning")
    return s, fn, res, rc, text.getvalue(), tmp


@pytest.mark.slow
def test_turning_metrics_and_imo_of_each_sample_are_its_own_single_run(turning_run):
    s, fn, res = turning_run[:3]
    assert fn.criteria == ["advance <= 4.5 L", "tactical diameter <= 5 L"]
    for i in (0, 5):
        ship = s.ship.replace(**{n: res.samples[f"param:{n}"][i] for n in s.fit_names})
        traj = M.turning(ship, 35.0, u0=8.0, n=80.0, dt=DT, duration=DURATION)
        m = M.metrics.turning_metrics(traj, ship)
        for k in ("advance_L", "tactical_diameter_L", "steady_diameter_L", "transfer_L"):
            np.testing.assert_allclose(res.outputs["metrics"][k][i], float(m[k]), rtol=1e-10, err_msg=k)
        np.testing.assert_allclose(res.outputs["imo"]["advance <= 4.5 L"]["measured"][i], float(m["advance_L"]),
                                   rtol=1e-10)
        assert res.outputs["imo"]["tactical diameter <= 5 L"]["limit"][i] == imo_rules.TACTICAL_LIMIT_L
        np.testing.assert_allclose(res.outputs["track"]["x"][i, -1], float(traj.x[-1]), rtol=1e-10)
        np.testing.assert_allclose(res.outputs["track"]["t"][i], np.arange(0, DURATION + 1, 10.0))
    rows = mc.imo_probabilities(res.outputs["imo"], fn.criteria)
    td = res.outputs["imo"]["tactical diameter <= 5 L"]["measured"]
    assert rows[1]["p_pass"] == np.mean(td <= 5.0)
    tb = mc.track_bands(res.outputs["track"])
    assert tb["n_used"] == 6 and tb["x"]["p50"] == np.median(res.outputs["track"]["x"], axis=0).tolist()


@pytest.mark.slow
def test_zigzag_limits_follow_each_samples_L_over_V(sr108):
    s = mc.Sampler(sr108, sr108.initial_state(u=8.0, n=80.0), params={"N_r": mc.Gaussian(0.05)},
                   state={"u": mc.Gaussian(1.5, relative=False)}, seed=2)
    fn = mc.manoeuvre_metric("zigzag", sr108, spec="10/10", dt=DT, duration=200.0, track_points=11)
    res = mc.run(fn, s, n=4, chunk_size=4)
    u = res.samples["state:u"]
    L = float(sr108.params["L"])
    lim = res.outputs["imo"]["10/10 first overshoot"]["limit"]
    np.testing.assert_allclose(lim, np.asarray(imo_rules.first_overshoot_limit_10(L / u)), rtol=1e-12)
    # P(pass) is the count of measured <= that sample's limit
    (first, _second) = mc.imo_probabilities(res.outputs["imo"], fn.criteria)
    assert first["p_pass"] == np.mean(res.outputs["metrics"]["overshoot_1_deg"] <= lim)
    assert np.ptp(lim) > 0 and first["limit_varies"]


def test_manoeuvre_metric_rejects_what_it_cannot_run(sr108):
    with pytest.raises(ValueError, match="choose one of"):
        mc.manoeuvre_metric("circle", sr108)
    with pytest.raises(M.ManoeuvreNotSupported):
        mc.manoeuvre_metric("stopping", sr108)
    with pytest.raises(ValueError, match="zigzag spec"):
        mc.manoeuvre_metric("zigzag", sr108, spec="10-10")
    with pytest.raises(ValueError, match="dt"):
        mc.manoeuvre_metric("turning", sr108, dt=0.0)


@pytest.mark.slow
def test_cli_from_fit_writes_metrics_bands_probabilities_and_plots(turning_run):
    from jaxship import csvio

    _s, _fn, api, rc, text, tmp = turning_run
    assert rc == 0, text
    assert api.computed == []                  # the API found the CLI's chunks under the same key
    assert "tactical diameter <= 5 L" in text and "P(pass)" in text
    cols, units = csvio.read_columns(tmp / "run" / "montecarlo.csv")     # --out defaults into --out-dir
    assert units["tactical_diameter_L"] == "L" and len(cols["param:N_r"]) == 6
    np.testing.assert_allclose(cols["tactical_diameter_L"], api.outputs["metrics"]["tactical_diameter_L"],
                               rtol=1e-9)   # the CSV's precision
    doc = json.loads((tmp / "mc.json").read_text())
    assert doc["metrics"]["tactical_diameter_L"]["n_finite"] == 6
    assert doc["metrics"]["tactical_diameter_L"]["percentiles"]["p50"] == \
        np.median(api.outputs["metrics"]["tactical_diameter_L"])
    assert doc["imo"][1]["criterion"] == "tactical diameter <= 5 L"
    assert len(doc["tracks"]["t"]) == 37
    assert (tmp / "mc_fan.png").stat().st_size > 10_000 and (tmp / "mc_metrics.png").exists()
