"""The removed jaxship/fast.py at a git revision against today's one rollout, in ONE process, same inputs:

    python -m benchmarks.compare_revisions [REV] [--reps N] [--old-deps] [--out PATH]

REV (default 066a18a, the last revision with jaxship/fast.py). A REV without jaxship/fast.py (any
later revision, e.g. the commit before an architecture change) is loaded whole: `git archive REV
jaxship` into a temporary folder as the package `jaxship_<rev>`, its imports renamed, so that its
`simulate` runs against today's in the same process, with the same calls on both sides (the ship,
states and controls are rebuilt as the old package's types inside the jitted functions).
Otherwise the old fast.py is read with
`git show REV:jaxship/fast.py` into a temporary module. It imports `get_stepper` (jaxship.integrate),
`son_nomoto` (only NAME and mass_matrix) and `Control, State, Trajectory, as_state` (jaxship.state);
by default those come from the working tree (they still provide what it needs); with --old-deps, or
when that import fails, jaxship/integrate.py and jaxship/models/son_nomoto.py are also read from REV
into temporary modules and the old fast.py is pointed at them.

Measured, interleaved (old and new alternate, in shuffled order, each repetition), medians:
  * one 600 s trial of sr108-mss (6000 RK4 steps, B = 1, float64), after compilation:
    old fast.final_state  vs  simulate(..., save="final", check=False, backend="fast", adjoint="checkpoint"),
    old fast.simulate     vs  simulate(..., check=False, backend="fast")            (the trajectory);
  * B = 10^4 x 200 steps final-state throughput, float64 and float32, 1 and 2 host devices (shard_map);
  * the gradient of a 64-coefficient trajectory loss with the parallel adjoint, and its ratio to the
    forward run (the same loss without gradient), old vs new.
Prints a table and writes benchmarks/results/compare_revisions.json (rendered into docs/benchmarks.md
by benchmarks/render.py).
"""

import argparse
import os
import sys

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()

import datetime  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import random  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

jax.config.update("jax_enable_x64", True)

import jaxship  # noqa: E402
from benchmarks.suite import (COEFF_GROUPS, DT, RPM, RUDDER, U0, batch_inputs, place, stats,  # noqa: E402
                              trial_controls)

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DEFAULT_REV = "066a18a"
SHIP = "sr108-mss"
TRIAL_STEPS = 6000


# ---- the old code ----------------------------------------------------------------------------------------

def git_show(rev, path):
    return subprocess.run(["git", "show", f"{rev}:{path}"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout


def _module_from_source(name, source, tmp):
    path = Path(tmp) / f"{name}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def has_fast_py(rev):
    return subprocess.run(["git", "cat-file", "-e", f"{rev}:jaxship/fast.py"], cwd=ROOT,
                          capture_output=True).returncode == 0


def load_package(rev):
    """The whole jaxship package at rev, imported as jaxship_<rev> (imports renamed)."""
    import io
    import re
    import tarfile

    name = f"jaxship_{rev}".replace("-", "_").replace("~", "_").replace("^", "_")
    tmp = Path(tempfile.mkdtemp(prefix="jaxship_rev_"))
    blob = subprocess.run(["git", "archive", "--format=tar", rev, "jaxship"], cwd=ROOT, capture_output=True,
                          check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(tmp, filter="data")
    (tmp / "jaxship").rename(tmp / name)
    word = re.compile(r"\bjaxship(?=[. ])")
    for path in (tmp / name).rglob("*.py"):
        path.write_text(word.sub(name, path.read_text()))
    sys.path.insert(0, str(tmp))
    return importlib.import_module(name)


def load_revision(rev, old_deps=False):
    """(the old fast module, where its dependencies came from)."""
    tmp = tempfile.mkdtemp(prefix="jaxship_rev_")
    src = git_show(rev, "jaxship/fast.py")
    if not old_deps:
        try:
            return _module_from_source(f"fast_{rev}", src, tmp), "working tree"
        except Exception as exc:  # noqa: BLE001  (fall back to the revision's own dependencies)
            print(f"old fast.py does not import against the working tree ({exc!r}); using {rev}'s modules",
                  flush=True)
    integ = _module_from_source(f"integrate_{rev}", git_show(rev, "jaxship/integrate.py"), tmp)
    sn = _module_from_source(f"son_nomoto_{rev}", git_show(rev, "jaxship/models/son_nomoto.py"), tmp)
    src = src.replace("from jaxship.integrate import get_stepper", f"from integrate_{rev} import get_stepper")
    src = src.replace("from jaxship.models import son_nomoto", f"import son_nomoto_{rev} as son_nomoto")
    assert sn.NAME == "son_nomoto" and hasattr(sn, "mass_matrix") and hasattr(integ, "get_stepper")
    return _module_from_source(f"fast_{rev}_own", src, tmp), f"{rev} (jaxship/integrate.py, jaxship/models/son_nomoto.py)"


# ---- the two sides, same signatures ------------------------------------------------------------------------

def new_final(s, x, c, steps):
    return jaxship.simulate(s, x, c, DT, steps, save="final", check=False, backend="fast", adjoint="checkpoint")


def new_trajectory(s, x, c, steps, adjoint=None):
    return jaxship.simulate(s, x, c, DT, steps, check=False, backend="fast", adjoint=adjoint)


def package_sides(pkg):
    """The old package's simulate, called exactly as today's (new_final, new_trajectory), on its own types."""
    old_ship = pkg.load_ship(SHIP)

    def conv(s, x, c):
        return old_ship.replace(params=dict(s.params)), pkg.State(*x), pkg.Control(*c)

    def final(s, x, c, steps):
        s, x, c = conv(s, x, c)
        return pkg.simulate(s, x, c, DT, steps, save="final", check=False, backend="fast", adjoint="checkpoint")

    def trajectory(s, x, c, steps, adjoint=None):
        s, x, c = conv(s, x, c)
        return pkg.simulate(s, x, c, DT, steps, check=False, backend="fast", adjoint=adjoint)

    return {"old": {"final": final, "trajectory": trajectory},
            "new": {"final": new_final, "trajectory": new_trajectory}}


def sides(old):
    return {
        "old": {"final": lambda s, x, c, n: old.final_state(s, x, c, DT, n),
                "trajectory": lambda s, x, c, n, adjoint="scan": old.simulate(s, x, c, DT, n, adjoint=adjoint),
                "forward_adjoint": "scan"},
        "new": {"final": new_final, "trajectory": new_trajectory},
    }


def interleaved(cases, reps):
    """{name: stats of wall seconds}: every repetition runs every case once, in a shuffled order."""
    for f, args in cases.values():
        jax.block_until_ready(f(*args))
    times = {k: [] for k in cases}
    rng = random.Random(0)
    for _ in range(reps):
        order = list(cases)
        rng.shuffle(order)
        for k in order:
            f, args = cases[k]
            t0 = time.perf_counter()
            jax.block_until_ready(f(*args))
            times[k].append(time.perf_counter() - t0)
    return {k: stats(v) for k, v in times.items()}


def final_fn(run, steps, ndev):
    if ndev == 1:
        return jax.jit(lambda s, x, c: run(s, x, c, steps))
    P = jax.sharding.PartitionSpec
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()[:ndev]), ("batch",))
    return jax.jit(jax.shard_map(lambda s, x, c: run(s, x, c, steps), mesh=mesh,
                                 in_specs=(P(), P("batch"), P("batch")), out_specs=P("batch"), check_vma=False))


# ---- measurements ------------------------------------------------------------------------------------------

def latency(sd, ship, reps):
    x0 = ship.initial_state(u=U0, n=RPM)
    c = jaxship.Control(jnp.asarray(RUDDER), jnp.asarray(RPM))
    cases = {}
    for side in ("old", "new"):
        cases[("final_state", side)] = (jax.jit(lambda s, x, c, f=sd[side]["final"]: f(s, x, c, TRIAL_STEPS)),
                                        (ship, x0, c))
        cases[("simulate", side)] = (jax.jit(lambda s, x, c, f=sd[side]["trajectory"]: f(s, x, c, TRIAL_STEPS)),
                                     (ship, x0, c))
    st = interleaved(cases, reps)
    out = {}
    for what in ("final_state", "simulate"):
        a = np.asarray(list(jax.tree.leaves(cases[(what, "old")][0](*cases[(what, "old")][1]))))
        b = np.asarray(list(jax.tree.leaves(cases[(what, "new")][0](*cases[(what, "new")][1]))))
        out[what] = {"old": st[(what, "old")], "new": st[(what, "new")],
                     "ratio_new_to_old": st[(what, "new")]["median"] / st[(what, "old")]["median"],
                     "ratio_new_to_old_min": st[(what, "new")]["min"] / st[(what, "old")]["min"],
                     "max_abs_diff": float(np.max(np.abs(a - b)))}
    out["steps"] = TRIAL_STEPS
    out["new_call"] = {"final_state": 'simulate(ship, x0, c, 0.1, 6000, save="final", check=False, backend="fast", '
                                      'adjoint="checkpoint")',
                       "simulate": 'simulate(ship, x0, c, 0.1, 6000, check=False, backend="fast")'}
    return out


def throughput(sd, ship, reps, B=10_000, steps=200):
    rows = []
    for dn in ("float64", "float32"):
        with jax.enable_x64(dn == "float64"):
            for ndev in (1, 2):
                x0, c = batch_inputs(B, jnp.dtype(dn))
                x0, c = place(x0, ndev), place(c, ndev)
                cases = {side: (final_fn(sd[side]["final"], steps, ndev), (ship, x0, c)) for side in ("old", "new")}
                st = interleaved(cases, reps)
                old_r, new_r = (B * steps / st[k]["median"] for k in ("old", "new"))
                rows.append({"dtype": dn, "devices": ndev, "B": B, "steps": steps,
                             "old": {"time": st["old"], "ship_steps_per_s": old_r},
                             "new": {"time": st["new"], "ship_steps_per_s": new_r}, "ratio_new_to_old": new_r / old_r})
                print(f"  {dn} {ndev} dev B=10^4 x {steps}: old {old_r / 1e6:6.2f}  new {new_r / 1e6:6.2f} M ship-steps/s"
                      f"  (new/old {new_r / old_r:.3f})", flush=True)
    return rows


def gradient(sd, ship, reps):
    names = ship.names(*COEFF_GROUPS)
    ctrl = trial_controls(TRIAL_STEPS)            # B = 1: a (steps,) series, the same layout old and new
    x0 = ship.initial_state(u=U0, n=RPM)
    meas = new_trajectory(ship, x0, ctrl, TRIAL_STEPS).state
    z = jnp.array([ship.params[n] for n in names]) * 1.05

    def loss_of(traj_fn, adjoint):
        def loss(zz):
            tr = traj_fn(ship.replace(**dict(zip(names, zz))), x0, ctrl, TRIAL_STEPS, adjoint=adjoint)
            s = tr.state if hasattr(tr, "state") else tr
            r = jnp.concatenate([s.psi - meas.psi, s.r * 100 - meas.r * 100, s.phi - meas.phi, s.u - meas.u])
            return 0.5 * jnp.sum(r ** 2)
        return loss

    fwd_adj = {side: sd[side].get("forward_adjoint") for side in ("old", "new")}
    cases = {}
    for side in ("old", "new"):
        cases[("forward", side)] = (jax.jit(loss_of(sd[side]["trajectory"], fwd_adj[side])), (z,))
        cases[("grad parallel", side)] = (jax.jit(jax.grad(loss_of(sd[side]["trajectory"], "parallel"))), (z,))
    st = interleaved(cases, reps)
    g_old = np.asarray(cases[("grad parallel", "old")][0](z))
    g_new = np.asarray(cases[("grad parallel", "new")][0](z))
    out = {"n_coefficients": len(names), "steps": TRIAL_STEPS,
           "loss": "0.5 sum of squared (psi, 100 r, phi, u) residuals against the true-coefficient trajectory, "
                   "coefficients 5% off"}
    for side in ("old", "new"):
        f, g = st[("forward", side)], st[("grad parallel", side)]
        out[side] = {"forward": f, "grad_parallel": g, "ratio_grad_to_forward": g["median"] / f["median"],
                     "ratio_grad_to_forward_min": g["min"] / f["min"]}
    out["grad_max_rel_diff_old_new"] = float(np.max(np.abs(g_old - g_new)) / np.max(np.abs(g_old)))
    return out


def table(res):
    L = [f"revision {res['revision']} ({res['old_dependencies']}) "
         f"against the working tree; medians of {res['reps']['latency']} (latency), {res['reps']['throughput']} "
         f"(throughput), {res['reps']['gradient']} (gradient) interleaved runs; load average "
         f"{res['load_average_start'][0]:.1f} -> {res['load_average_end'][0]:.1f}", "",
         f"{'measurement':58s} {'old':>12s} {'new':>12s} {'new/old':>8s}"]
    for what, label in (("final_state", "600 s trial, final state (ms)"), ("simulate", "600 s trial, trajectory (ms)")):
        r = res["latency"][what]
        L.append(f"{label:58s} {r['old']['median'] * 1e3:12.2f} {r['new']['median'] * 1e3:12.2f} "
                 f"{r['ratio_new_to_old']:8.3f}")
    for r in res["throughput"]:
        label = f"B=10^4 x {r['steps']} {r['dtype']} {r['devices']} dev (M ship-steps/s)"
        L.append(f"{label:58s} {r['old']['ship_steps_per_s'] / 1e6:12.2f} {r['new']['ship_steps_per_s'] / 1e6:12.2f} "
                 f"{r['ratio_new_to_old']:8.3f}")
    g = res["gradient"]
    for key, label in (("forward", "forward loss (ms)"), ("grad_parallel", "grad, adjoint='parallel' (ms)")):
        L.append(f"{label:58s} {g['old'][key]['median'] * 1e3:12.2f} {g['new'][key]['median'] * 1e3:12.2f} "
                 f"{g['new'][key]['median'] / g['old'][key]['median']:8.3f}")
    L.append(f"{'gradient / forward':58s} {g['old']['ratio_grad_to_forward']:12.2f} "
             f"{g['new']['ratio_grad_to_forward']:12.2f}")
    L.append(f"{'gradient / forward (fastest runs)':58s} {g['old']['ratio_grad_to_forward_min']:12.2f} "
             f"{g['new']['ratio_grad_to_forward_min']:12.2f}")
    L.append(f"gradients old vs new agree to {g['grad_max_rel_diff_old_new']:.1e} (relative); final states to "
             f"{res['latency']['final_state']['max_abs_diff']:.1e} (absolute)")
    return "\n".join(L)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.compare_revisions", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("rev", nargs="?", default=DEFAULT_REV, help=f"git revision with jaxship/fast.py (default {DEFAULT_REV})")
    ap.add_argument("--reps", type=int, default=41, help="repetitions of the B = 1 trial (default 41)")
    ap.add_argument("--old-deps", action="store_true", help="read integrate.py and son_nomoto.py from REV as well")
    ap.add_argument("--out", default=str(RESULTS / "compare_revisions.json"))
    args = ap.parse_args(argv)
    if has_fast_py(args.rev):
        old, deps = load_revision(args.rev, args.old_deps)
        deps = f"old jaxship/fast.py, dependencies from {deps}"
        sd = sides(old)
    else:
        pkg = load_package(args.rev)
        deps = f"the whole package at {args.rev}: its jaxship.simulate, imported as {pkg.__name__}"
        sd = package_sides(pkg)
    ship = jaxship.load_ship(SHIP)
    reps = {"latency": args.reps, "throughput": max(5, args.reps // 4), "gradient": max(7, args.reps // 3)}
    res = {"command": "python -m benchmarks.compare_revisions " + " ".join(argv if argv is not None else sys.argv[1:]),
           "revision": args.rev, "old_dependencies": deps, "ship": SHIP, "dt": DT, "reps": reps,
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "jax": jax.__version__, "devices": [str(d) for d in jax.local_devices()],
           "load_average_start": list(os.getloadavg())}
    print(f"[latency] old side from {args.rev} ({deps})", flush=True)
    res["latency"] = latency(sd, ship, reps["latency"])
    print("[throughput]", flush=True)
    res["throughput"] = throughput(sd, ship, reps["throughput"])
    print("[gradient]", flush=True)
    res["gradient"] = gradient(sd, ship, reps["gradient"])
    res["load_average_end"] = list(os.getloadavg())
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print()
    print(table(res))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
