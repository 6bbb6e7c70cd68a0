"""The benchmark sections run by `python -m benchmarks` (which sets XLA_FLAGS first)."""

from __future__ import annotations

import collections
import datetime
import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxship  # noqa: E402
from jaxship import backends, integrate, montecarlo  # noqa: E402
from jaxship.state import State  # noqa: E402

from benchmarks.numpy_batch import NumpyShip, per_step_final, solve_ivp_trial  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DT = 0.1
SHIP = "sr108-mss"          # the preset tests/mss_container.py transcribes: the same model for every baseline
RUDDER = math.radians(10.0)
RPM = 80.0
U0 = 8.0
COEFF_GROUPS = ("hull", "roll", "rudder", "propeller")
TRIAL_STEPS = 6000          # one 600 s trial at DT
# Blanke & Jensen beside Son & Nomoto in the throughput table: KVLCC2 at its own approach point
BJ_SHIP = "kvlcc2-bj"
BJ_U0 = 8.036910965296892   # U_norm of kvlcc2-bj (m/s)
BJ_RPM = 91.6               # n_norm of kvlcc2-bj (rpm)
# start (u, n) and rudder spread of each benchmarked ship
OPERATING = {SHIP: (U0, RPM, RUDDER), BJ_SHIP: (BJ_U0, BJ_RPM, RUDDER)}
IMPL_FAST = "jaxship.simulate backend=fast"
IMPL_FAST_ARG = "jaxship.simulate backend=fast, ship as a jit argument"
IMPL_READABLE = "jaxship.simulate backend=readable"


def rollout_final(ship, x0, ctrl, steps):
    """The final-state rollout every throughput figure times: the one rollout with nothing stored per step
    (what the removed fast.final_state did: fast backend, checkpointed scan body, no checks)."""
    return jaxship.simulate(ship, x0, ctrl, DT, steps, save="final", check=False, backend="fast", adjoint="checkpoint")


# ---- timing ----------------------------------------------------------------------------------------------

def stats(values):
    v = np.asarray(values, dtype=float)
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()),
            "q25": float(np.percentile(v, 25)), "q75": float(np.percentile(v, 75)), "n": int(v.size)}


def measure(run, reps, setup=None):
    """Wall seconds of run() (blocked until ready) over reps; setup() builds fresh inputs outside the timing."""
    wall, cpu = [], []
    for _ in range(reps):
        args = setup() if setup else ()
        t0, c0 = time.perf_counter(), time.process_time()
        jax.block_until_ready(run(*args))
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    out = stats(wall)
    out["cpu_median"] = float(np.median(cpu))
    return out


def compile_time(jitted, *args):
    t0 = time.perf_counter()
    lowered = jitted.lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    return compiled, {"trace_lower_s": t1 - t0, "compile_s": t2 - t1, "total_s": t2 - t0}


def rate(count, st):
    """count per second from a timing's stats (median, and the range from max/min time)."""
    return {"median": count / st["median"], "low": count / st["max"], "high": count / st["min"]}


# ---- inputs ----------------------------------------------------------------------------------------------

def batch_inputs(B, dtype, ship_name=SHIP):
    """B ships at the ship's start (u, n), rudder commands spread over +-10 deg, held (fields of shape (B,))."""
    u0, rpm, rudder = OPERATING[ship_name]
    x0 = State(*(jnp.full((B,), v, dtype=dtype) for v in (u0, 0, 0, 0, 0, 0, 0, 0, 0, rpm)))
    ctrl = jaxship.Control(jnp.linspace(-rudder, rudder, B, dtype=dtype) if B > 1 else jnp.full((1,), rudder, dtype),
                           jnp.full((B,), rpm, dtype=dtype))
    return x0, ctrl


def steps_for(B, budget):
    return int(min(6000, max(20, budget // B)))


def fast_final_fn(steps, ndev, donate=True, ship=None):
    """jit(ship, x0, ctrl) -> final State of rollout_final; over ndev devices the batch is sharded (shard_map).

    With `ship` given, the ship is a constant of the compiled function instead (jit(x0, ctrl)), as in a
    Monte-Carlo run whose unperturbed coefficients are known when it is traced: a model's fast form may then
    leave out terms whose coefficient is 0 (Blanke & Jensen does)."""
    kw = {"donate_argnums": 1 if ship is None else 0} if donate else {}
    run = (lambda s, x, c: rollout_final(s, x, c, steps)) if ship is None else \
        (lambda x, c: rollout_final(ship, x, c, steps))
    if ndev == 1:
        return jax.jit(run, **kw)
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()[:ndev]), ("batch",))
    P = jax.sharding.PartitionSpec
    specs = (P("batch"), P("batch")) if ship is not None else (P(), P("batch"), P("batch"))
    f = jax.shard_map(run, mesh=mesh, in_specs=specs, out_specs=P("batch"), check_vma=False)
    return jax.jit(f, **kw)


def place(tree, ndev):
    if ndev == 1:
        return tree
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()[:ndev]), ("batch",))
    sh = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))
    return jax.tree.map(lambda a: jax.device_put(a, sh), tree)


# ---- sections --------------------------------------------------------------------------------------------

def load_mss_container():
    """tests/mss_container.py (the MSS container.m transcription) as (container(x, ui), source), or None."""
    import importlib.util

    path = ROOT / "tests" / "mss_container.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location("mss_container", path)
    mss = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mss)
    return mss.container, "tests/mss_container.py (MSS container.m transcription)"


def numpy_batch_inputs(B):
    """The inputs of batch_inputs(B, float64) for the NumPy baselines: x (10, B), c (2, B)."""
    x0, ctrl = batch_inputs(B, jnp.float64)
    return np.stack([np.asarray(a) for a in x0]), np.stack([np.asarray(a) for a in ctrl])


def section_baselines(cfg, ship):
    out = {}
    ns = NumpyShip(ship.params)
    x0 = np.array([U0, 0, 0, 0, 0, 0, 0, 0, 0, RPM])
    ui = np.array([RUDDER, RPM])
    steps = cfg["numpy_steps"]
    final = fast_final_fn(steps, 1, donate=False)
    ref = np.asarray(list(final(ship, State(*(jnp.asarray(v) for v in x0)), jaxship.Control(*(jnp.asarray(v) for v in ui)))))
    found = load_mss_container()
    if found is not None:
        container, source = found
    else:
        container = lambda x, u: ns.derivatives(x.reshape(10, 1), u.reshape(2, 1))[:, 0]  # noqa: E731
        source = "benchmarks/numpy_batch.py with B = 1"
    end = per_step_final(container, x0, ui, DT, steps)
    st = measure(lambda: per_step_final(container, x0, ui, DT, steps), cfg["reps_slow"])
    out["numpy_per_step"] = {"source": source, "steps": steps, "time": st, "steps_per_s": rate(steps, st),
                             "max_rel_diff_vs_fast": float(np.max(np.abs(end - ref) / (np.abs(ref) + 1e-9)))}
    B = cfg.get("numpy_batch_B", 10_000)
    bsteps = cfg["numpy_batch_steps"]
    xb, cb = numpy_batch_inputs(B)
    endb = ns.final_state(xb, cb, DT, bsteps)
    refb = np.asarray(list(fast_final_fn(bsteps, 1, donate=False)(ship, *batch_inputs(B, jnp.float64))))
    st = measure(lambda: ns.final_state(xb, cb, DT, bsteps), cfg["reps_slow"])
    out["numpy_batch"] = {"source": "benchmarks/numpy_batch.py", "B": B, "steps": bsteps, "time": st,
                          "ship_steps_per_s": rate(B * bsteps, st),
                          "max_rel_diff_vs_fast": float(np.max(np.abs(endb - refb) / (np.abs(refb) + 1e-9)))}
    duration = cfg.get("ivp_duration_s", 600.0)
    y, nfev = solve_ivp_trial(ns, x0, ui, duration)
    st = measure(lambda: solve_ivp_trial(ns, x0, ui, duration), cfg["reps_slow"])
    n_rk4 = int(round(duration / DT))
    ref600 = np.asarray(list(fast_final_fn(n_rk4, 1, donate=False)(
        ship, State(*(jnp.asarray(v) for v in x0)), jaxship.Control(*(jnp.asarray(v) for v in ui)))))
    out["scipy_solve_ivp"] = {"method": "RK45 rtol 1e-6 atol 1e-9", "duration_s": duration, "rhs_evaluations": int(nfev),
                              "time": st, "heading_diff_vs_rk4_deg": float(np.degrees(abs(y[5] - ref600[5])))}
    return out


def throughput_row(ship, ship_name, dtype_name, ndev, B, steps, reps, constant=True):
    """One throughput measurement: rollout_final of B ships (batch_inputs) for `steps` steps, the ship a
    constant of the compiled function (the Monte-Carlo case; see fast_final_fn), or with constant=False
    a jit argument (every coefficient traced)."""
    dtype = jnp.dtype(dtype_name)
    x0, ctrl = batch_inputs(B, dtype, ship_name)
    f = fast_final_fn(steps, ndev, ship=ship if constant else None)
    ctrl_p = place(ctrl, ndev)
    lead = () if constant else (ship,)
    fresh = lambda: lead + (place(jax.tree.map(jnp.copy, x0), ndev), ctrl_p)  # noqa: E731  (x0 is donated)
    compiled, ct = compile_time(f, *fresh())
    end = jax.block_until_ready(compiled(*fresh()))
    st = measure(compiled, reps, setup=fresh)
    return {"impl": IMPL_FAST if constant else IMPL_FAST_ARG, "ship": ship_name, "model": ship.model.NAME, "dtype": dtype_name, "devices": ndev,
            "B": B, "steps": steps, "time": st, "compile": ct, "ship_steps_per_s": rate(B * steps, st),
            "finite": bool(all(np.isfinite(np.asarray(a)).all() for a in end))}


def section_throughput(cfg, ship, bj_ship=None):
    """ship-steps/s of the one rollout (fast backend, final state) for Son & Nomoto (`ship`) and, beside it at
    the same B, dtype and devices, Blanke & Jensen (`bj_ship`); then the readable backend at one size."""
    rows = []
    ndevs = sorted({1, len(jax.local_devices())})
    ships = [(SHIP, ship)] + ([(BJ_SHIP, bj_ship)] if bj_ship is not None else [])
    for dtype_name in ("float64", "float32"):
        with jax.enable_x64(dtype_name == "float64"):
            for ndev in ndevs:
                for B in cfg["batch_sizes"]:
                    if B % ndev:
                        continue
                    steps = steps_for(B, cfg["ship_step_budget"])
                    for constant in ((True, False) if B == 10_000 else (True,)):
                        for name, s in ships:
                            rows.append(throughput_row(s, name, dtype_name, ndev, B, steps, cfg["reps"], constant))
                            print(f"  {name:>10} {dtype_name} dev={ndev} B={B:>6} steps={steps:>5}"
                                  f"{'' if constant else ' (ship as argument)'}: "
                                  f"{rows[-1]['ship_steps_per_s']['median'] / 1e6:8.3f} M ship-steps/s", flush=True)
    # the readable backend: the equations as written, a batch by jax.vmap of the single-ship rollout
    B, steps = cfg.get("readable_B", 10_000), cfg["readable_steps"]
    x0, ctrl = batch_inputs(B, jnp.float64)
    f = jax.jit(lambda s, x, c: jaxship.simulate(s, x, c, DT, steps, save="final", check=False, backend="readable"))
    compiled, ct = compile_time(f, ship, x0, ctrl)
    jax.block_until_ready(compiled(ship, x0, ctrl))
    st = measure(compiled, cfg["reps"], setup=lambda: (ship, x0, ctrl))
    rows.append({"impl": IMPL_READABLE, "ship": SHIP, "model": ship.model.NAME, "dtype": "float64", "devices": 1,
                 "B": B, "steps": steps, "time": st, "compile": ct, "ship_steps_per_s": rate(B * steps, st)})
    print(f"  readable f64 B={B}: {rows[-1]['ship_steps_per_s']['median'] / 1e6:.3f} M ship-steps/s", flush=True)
    return rows


LATENCY_CASES = {   # name -> simulate keyword arguments (one 600 s trial, B = 1, float64)
    "simulate backend=fast (trajectory)": dict(backend="fast"),
    "simulate backend=fast save=final": dict(backend="fast", save="final", adjoint="checkpoint"),
    "simulate backend=readable (trajectory)": dict(backend="readable"),
}
LATENCY_TRAJECTORY = "simulate backend=fast (trajectory)"
LATENCY_FINAL = "simulate backend=fast save=final"


def section_latency(cfg, ship):
    out = {}
    x0 = ship.initial_state(u=U0, n=RPM)
    ctrl = jaxship.Control(jnp.asarray(RUDDER), jnp.asarray(RPM))
    steps = cfg.get("trial_steps", TRIAL_STEPS)
    cases = {name: jax.jit(lambda s, x, c, kw=kw: jaxship.simulate(s, x, c, DT, steps, check=False, **kw))
             for name, kw in LATENCY_CASES.items()}
    for name, f in cases.items():
        compiled, ct = compile_time(f, ship, x0, ctrl)
        jax.block_until_ready(compiled(ship, x0, ctrl))
        st = measure(compiled, cfg["reps_latency"], setup=lambda: (ship, x0, ctrl))
        out[name] = {"steps": steps, "time": st, "compile": ct}
        print(f"  latency {name}: {st['median'] * 1e3:.2f} ms (compile {ct['total_s']:.2f} s)", flush=True)
    # what bounds one ship: kernels launched per step in the compiled loop body
    compiled = cases[LATENCY_FINAL].lower(ship, x0, ctrl).compile()
    out["kernels_per_step"] = count_loop_kernels(compiled.as_text())
    return out


def count_loop_kernels(hlo):
    """Fusions / custom calls / ops executed per iteration of the innermost while bodies (a per-step count)."""
    bodies = re.findall(r"body=%?([\w.\-]+)", hlo)
    counts = {}
    for body in set(bodies):
        m = re.search(r"\n%?" + re.escape(body) + r" [^\n]*\{\n(.*?)\n\}", hlo, re.S)
        if not m:
            continue
        text = m.group(1)
        counts[body] = len(re.findall(r"= [^=]*? (fusion|custom-call|while|conditional|call)\(", text))
    return counts


def trial_controls(steps):
    t = np.arange(steps) * DT
    delta_c = RUDDER * np.sign(np.sin(2 * np.pi * t / 100.0) + 1e-12)   # a +-10 deg square wave, 100 s period
    return jaxship.Control(jnp.asarray(delta_c), jnp.full((steps,), RPM))


def gradient_problem(ship, steps):
    """The 64-coefficient trajectory-loss problem: (names, z, residuals(z, adjoint), loss(z, adjoint)).
    The 'measurement' is the trajectory at the true coefficients; z starts 5% off."""
    names = ship.names(*COEFF_GROUPS)
    ctrl = trial_controls(steps)
    x0 = ship.initial_state(u=U0, n=RPM)
    meas = jaxship.simulate(ship, x0, ctrl, DT, steps, check=False, backend="fast").state
    z = jnp.array([ship.params[n] for n in names]) * 1.05

    def residuals(zz, adjoint="scan"):
        tr = jaxship.simulate(ship.replace(**dict(zip(names, zz))), x0, ctrl, DT, steps, check=False,
                              backend="fast", adjoint=adjoint).state
        return jnp.concatenate([tr.psi - meas.psi, tr.r * 100 - meas.r * 100, tr.phi - meas.phi, tr.u - meas.u])

    def loss(zz, adjoint="scan"):
        return 0.5 * jnp.sum(residuals(zz, adjoint) ** 2)

    return names, z, residuals, loss


def section_gradients(cfg, ship):
    steps = cfg.get("grad_steps", TRIAL_STEPS)
    names, z, residuals, loss = gradient_problem(ship, steps)
    cases = {
        "forward loss": jax.jit(loss),
        "forward residuals": jax.jit(residuals),
        "grad reverse (checkpointed scan)": jax.jit(jax.grad(lambda zz: loss(zz, "checkpoint"))),
        "grad reverse (parallel linearisation)": jax.jit(jax.grad(lambda zz: loss(zz, "parallel"))),
        "grad forward (jacfwd of loss)": jax.jit(jax.jacfwd(loss)),
        "jacobian jacfwd (batched JVPs)": jax.jit(jax.jacfwd(residuals)),
    }
    out = {"n_coefficients": len(names), "steps": steps, "n_residuals": 4 * (steps + 1)}
    for name, f in cases.items():
        compiled, ct = compile_time(f, z)
        jax.block_until_ready(compiled(z))
        st = measure(compiled, cfg["reps_grad"], setup=lambda: (z,))
        out[name] = {"time": st, "compile": ct}
        print(f"  {name}: {st['median'] * 1e3:.1f} ms (compile {ct['total_s']:.1f} s)", flush=True)
    fwd = out["forward loss"]["time"]["median"]
    for name in ("grad reverse (checkpointed scan)", "grad reverse (parallel linearisation)",
                 "grad forward (jacfwd of loss)"):
        out[name]["ratio_to_forward"] = out[name]["time"]["median"] / fwd
    out["jacobian jacfwd (batched JVPs)"]["ratio_to_forward"] = (
        out["jacobian jacfwd (batched JVPs)"]["time"]["median"] / out["forward residuals"]["time"]["median"])
    out["kernels_per_step"] = {
        "forward": count_loop_kernels(cases["forward loss"].lower(z).compile().as_text()),
        "grad reverse": count_loop_kernels(cases["grad reverse (checkpointed scan)"].lower(z).compile().as_text()),
        "jacobian": count_loop_kernels(cases["jacobian jacfwd (batched JVPs)"].lower(z).compile().as_text())}
    g1, g2 = np.asarray(cases["grad reverse (checkpointed scan)"](z)), np.asarray(cases["grad forward (jacfwd of loss)"](z))
    out["reverse_vs_forward_grad_max_rel_diff"] = float(np.max(np.abs(g1 - g2)) / np.max(np.abs(g2)))
    g3 = np.asarray(cases["grad reverse (parallel linearisation)"](z))
    out["parallel_vs_scan_grad_max_rel_diff"] = float(np.max(np.abs(g3 - g1)) / np.max(np.abs(g1)))
    return out


def section_montecarlo(cfg, ship):
    x0 = ship.initial_state(u=U0, n=RPM)
    sampler = montecarlo.Sampler(ship, x0, params={"N_r": montecarlo.Gaussian(0.1), "Y_v": montecarlo.Gaussian(0.1),
                                                   "A_R": montecarlo.Uniform(0.1)},
                                 state={"u": montecarlo.Gaussian(0.2, relative=False)}, seed=0)
    steps = cfg["mc_steps"]
    fn = montecarlo.final_state_metric(jaxship.Control(RUDDER, RPM), dt=DT, steps=steps)
    stamps = []
    t0 = time.perf_counter()
    res = montecarlo.run(fn, sampler, n=cfg["mc_n"], chunk_size=cfg["mc_chunk"],
                         on_chunk=lambda c, o: stamps.append(time.perf_counter()))
    per_chunk = np.diff(np.array([t0] + stamps))
    steady = per_chunk[1:] if len(per_chunk) > 1 else per_chunk
    st = stats(steady)
    return {"n": cfg["mc_n"], "chunk": cfg["mc_chunk"], "steps_per_sample": steps, "devices": len(jax.local_devices()),
            "first_chunk_s_incl_compile": float(per_chunk[0]), "chunk_time": st,
            "samples_per_s": rate(cfg["mc_chunk"], st),
            "ship_steps_per_s": rate(cfg["mc_chunk"] * steps, st),
            "psi_final_deg_mean_sd": [float(np.degrees(res.outputs.psi.mean())), float(np.degrees(res.outputs.psi.std()))]}


def section_mc_memory(cfg):
    cmd = [sys.executable, "-m", "benchmarks.mc_memory", "--n", str(cfg["mem_n"]), "--steps", str(cfg["mem_steps"]),
           "--chunk", str(cfg["mem_chunk"]), "--devices", str(len(jax.local_devices()))]
    env = dict(os.environ)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=1200)
    if proc.returncode != 0:
        return {"error": proc.stderr[-2000:], "command": " ".join(cmd[1:])}
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["command"] = "python " + " ".join(cmd[1:])
    return out


def jaxpr_counts(fn, *args):
    eqns = collections.Counter()

    def walk(jaxpr):
        for e in jaxpr.eqns:
            eqns[e.primitive.name] += 1
            for sub in jax.core.subjaxprs(e) if hasattr(jax.core, "subjaxprs") else []:
                walk(sub)
            for p in e.params.values():
                inner = getattr(p, "jaxpr", None)
                if inner is not None and hasattr(inner, "eqns"):
                    walk(inner)
    walk(jax.make_jaxpr(fn)(*args).jaxpr)
    arith = sum(eqns[k] for k in ("mul", "add", "sub", "neg", "div", "max", "min", "abs", "select_n", "gt", "lt"))
    trans = sum(eqns[k] for k in ("sin", "cos", "sqrt", "rsqrt", "atan", "atan2", "exp", "log", "tan"))
    return {"elementwise_ops": int(arith), "transcendentals": int(trans), "divides": int(eqns["div"])}


def stacked_step(ship, backend="fast", dtype=jnp.float64):
    """(f, step): the backend's derivative and the RK4 step simulate runs, on the stacked state v (10, B)."""
    f = backends.get(backend, ship).derivative(backends.cast_params(ship, dtype))
    return f, (lambda v, c: integrate.rk4_step(f, v, c, DT))


def cost_entry(ship, ship_name, backend, B):
    x0, ctrl = batch_inputs(B, jnp.float64, ship_name)
    v = jnp.stack(list(x0))
    f, step = stacked_step(ship, backend)
    ca = jax.jit(step).lower(v, ctrl).compile().cost_analysis()
    cd = jax.jit(f).lower(v, ctrl).compile().cost_analysis()
    small = jnp.stack([a[:4] for a in x0]), jaxship.Control(*(a[:4] for a in ctrl))
    return {"ship": ship_name, "backend": backend,
            "compiled_flops_per_derivative": cd.get("flops", 0) / B,
            "compiled_transcendentals_per_derivative": cd.get("transcendentals", 0) / B,
            "compiled_flops_per_ship_step": ca.get("flops", 0) / B,
            "compiled_transcendentals_per_ship_step": ca.get("transcendentals", 0) / B,
            "compiled_bytes_per_ship_step": ca.get("bytes accessed", 0) / B,
            "jaxpr_per_derivative": jaxpr_counts(f, *small)}


def section_cost(cfg, ship, bj_ship=None):
    """XLA's cost analysis of one stacked RK4 step (the step simulate's scan runs) and of one derivative.
    The readable backend's step is the same function vmapped over the batch (how simulate runs it)."""
    B = cfg.get("cost_B", 10_000)
    out = {"fast": cost_entry(ship, SHIP, "fast", B)}
    # readable: simulate vmaps the single-ship step; here the vmapped derivative on the stacked state
    x0, ctrl = batch_inputs(B, jnp.float64)
    f_read = backends.get("readable", ship).derivative(ship)
    f_vm = jax.vmap(f_read, in_axes=(1, 0), out_axes=1)
    step_vm = lambda v, c: integrate.rk4_step(f_vm, v, c, DT)  # noqa: E731
    v = jnp.stack(list(x0))
    ca = jax.jit(step_vm).lower(v, ctrl).compile().cost_analysis()
    cd = jax.jit(f_vm).lower(v, ctrl).compile().cost_analysis()
    out["readable"] = {"ship": SHIP, "backend": "readable",
                       "compiled_flops_per_derivative": cd.get("flops", 0) / B,
                       "compiled_transcendentals_per_derivative": cd.get("transcendentals", 0) / B,
                       "compiled_flops_per_ship_step": ca.get("flops", 0) / B,
                       "compiled_transcendentals_per_ship_step": ca.get("transcendentals", 0) / B,
                       "compiled_bytes_per_ship_step": ca.get("bytes accessed", 0) / B,
                       "jaxpr_per_derivative": jaxpr_counts(f_read, jnp.stack([a[0] for a in x0]),
                                                            jaxship.Control(*(a[0] for a in ctrl)))}
    if bj_ship is not None:
        out["fast " + BJ_SHIP] = cost_entry(bj_ship, BJ_SHIP, "fast", B)
    # the machine: a float64 matmul on one device
    n = cfg.get("matmul_n", 1024)
    a = jnp.asarray(np.random.default_rng(0).standard_normal((n, n)))
    mm = jax.jit(lambda a: a @ a)
    jax.block_until_ready(mm(a))
    st = measure(mm, 7, setup=lambda: (a,))
    out["matmul_f64_gflops"] = {"n": n, "time": st, "gflops": 2 * n**3 / st["median"] / 1e9}
    return out


def section_fit(cfg):
    path = RESULTS / "fit_timing.json"
    script = ROOT / "benchmarks" / "fit_timing.py"
    if not script.exists():
        return {"note": "benchmarks/fit_timing.py does not exist; fit timing skipped"}
    if cfg["with_fit"]:
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=ROOT, timeout=1800)
        if proc.returncode != 0:
            return {"error": proc.stderr[-2000:]}
        source = "rerun in this benchmark run"
    else:
        source = "read from benchmarks/results/fit_timing.json (not rerun; use --with-fit)"
    if not path.exists():
        return {"note": "no benchmarks/results/fit_timing.json; run benchmarks/fit_timing.py or use --with-fit"}
    d = json.loads(path.read_text())
    a = d.get("all_coefficients", {})
    return {"source": source, "command": d.get("command"), "n_free": a.get("n_free"), "iterations": a.get("iterations"),
            "fit_s_after_compilation": a.get("fit_s_after_compilation"),
            "compile_plus_first_jacobian_s": a.get("compile_plus_first_jacobian_s"), "status": a.get("status"),
            "file_mtime": datetime.datetime.fromtimestamp(path.stat().st_mtime, datetime.timezone.utc).isoformat()}


def section_losses(cfg):
    """Time per LM iteration, output error against filter error, on the main job, both in one process
    (python -m benchmarks.filter_error_study --timing: float64, so not in this process)."""
    path = RESULTS / "loss_iteration_timing.json"
    if cfg["with_fit"]:
        proc = subprocess.run([sys.executable, "-m", "benchmarks.filter_error_study", "--timing"], capture_output=True,
                              text=True, cwd=ROOT, timeout=3600)
        if proc.returncode != 0:
            return {"error": proc.stderr[-2000:]}
    if not path.exists():
        return {"note": "no benchmarks/results/loss_iteration_timing.json; run python -m "
                        "benchmarks.filter_error_study --timing or use --with-fit"}
    return json.loads(path.read_text())


# ---- driver ----------------------------------------------------------------------------------------------

def config(args):
    if args.quick:
        return {"batch_sizes": [1, 100, 10_000], "ship_step_budget": 1_000_000, "reps": 3, "reps_slow": 3,
                "reps_latency": 5, "reps_grad": 3, "numpy_steps": 300, "numpy_batch_steps": 5, "readable_steps": 20,
                "mc_n": 40_000, "mc_chunk": 10_000, "mc_steps": 300, "mem_n": 200_000, "mem_steps": 50,
                "mem_chunk": 50_000, "with_fit": args.with_fit, "mode": "quick"}
    return {"batch_sizes": [1, 10, 100, 1000, 10_000, 100_000], "ship_step_budget": 1_000_000, "reps": 5,
            "reps_slow": 5, "reps_latency": 11, "reps_grad": 5, "numpy_steps": 1000, "numpy_batch_steps": 10,
            "readable_steps": 50, "mc_n": 100_000, "mc_chunk": 20_000, "mc_steps": 600, "mem_n": 1_000_000,
            "mem_steps": 100, "mem_chunk": 50_000, "with_fit": args.with_fit, "mode": "full"}


def environment():
    return {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "python": platform.python_version(), "jax": jax.__version__, "numpy": np.__version__,
            "machine": platform.machine(), "processor": _cpu_name(), "cpu_count": os.cpu_count(),
            "devices": [str(d) for d in jax.local_devices()], "xla_flags": os.environ.get("XLA_FLAGS", ""),
            "load_average_start": list(os.getloadavg())}


def _cpu_name():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main(args):
    cfg = config(args)
    out_path = Path(args.out) if args.out else RESULTS / "benchmarks.json"
    out_path.parent.mkdir(parents=True, exist_ok=True)
    ship = jaxship.load_ship(SHIP)
    bj_ship = jaxship.load_ship(BJ_SHIP)
    results = {"command": "python -m benchmarks" + (" --quick" if args.quick else "") + (" --with-fit" if args.with_fit else ""),
               "config": cfg, "ship": SHIP, "bj_ship": BJ_SHIP, "dt": DT, "environment": environment()}
    sections = [("baselines", lambda: section_baselines(cfg, ship)),
                ("throughput", lambda: section_throughput(cfg, ship, bj_ship)),
                ("latency", lambda: section_latency(cfg, ship)),
                ("gradients", lambda: section_gradients(cfg, ship)),
                ("montecarlo", lambda: section_montecarlo(cfg, ship)),
                ("mc_memory", lambda: section_mc_memory(cfg)),
                ("cost", lambda: section_cost(cfg, ship, bj_ship)),
                ("fit", lambda: section_fit(cfg)),
                ("losses", lambda: section_losses(cfg))]
    only = set(args.only.split(",")) if args.only else None
    t_start = time.perf_counter()
    for name, run in sections:
        if only and name not in only:
            continue
        print(f"[{name}]", flush=True)
        t0 = time.perf_counter()
        results[name] = run()
        results.setdefault("section_wall_s", {})[name] = time.perf_counter() - t0
        results["environment"]["load_average_end"] = list(os.getloadavg())
        results["total_wall_s"] = time.perf_counter() - t_start
        out_path.write_text(json.dumps(results, indent=1))
    print(f"wrote {out_path}")
    if not only and out_path.resolve() == (RESULTS / "benchmarks.json").resolve():
        from benchmarks import render

        md = ROOT / "docs" / "benchmarks.md"
        md.write_text(render.render(results))
        print(f"wrote {md}")
    return 0
