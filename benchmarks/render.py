"""Render benchmarks/results/benchmarks.json as docs/benchmarks.md:

    python -m benchmarks.render [results.json] [out.md]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FAST = "jaxship.simulate backend=fast"        # impl labels written by benchmarks/suite.py
READABLE = "jaxship.simulate backend=readable"
SN, BJ = "sr108-mss", "kvlcc2-bj"
LAT_TRAJ = "simulate backend=fast (trajectory)"
LAT_FINAL = "simulate backend=fast save=final"

TARGETS = """
## Where the numbers come from

Every figure is the median of repeated runs in one process; brackets give the
range (fastest to slowest run) or the quartiles where said. Rates divide the
work by the median time. The model is the Son & Nomoto SR108 with MSS
conventions (`sr108-mss`), RK4, dt = 0.1 s, start at 8 m/s and 80 rpm,
rudder commands spread over +-10 deg across a batch. All baselines use the
same model and inputs; their final states are checked against the one rollout,
`jaxship.simulate(..., backend="fast")` (column "agrees to"). A Blanke & Jensen
ship (`kvlcc2-bj`, KVLCC2, start at U_norm = 8.04 m/s and n_norm = 91.6 rpm,
the same rudder spread) runs beside it in the throughput table.

The machine was shared with other work while this ran (see the load
average); absolute rates are depressed by that, ratios against the
baselines measured in the same run much less so.
"""


def fmt_rate(r, scale=1e6, digits=2):
    return f"{r['median'] / scale:.{digits}f} [{r['low'] / scale:.{digits}f}-{r['high'] / scale:.{digits}f}]"


def fmt_time(t, scale=1e3, unit="ms", digits=2):
    return f"{t['median'] * scale:.{digits}f} {unit} [{t['min'] * scale:.{digits}f}-{t['max'] * scale:.{digits}f}]"


def find(rows, **kw):
    for r in rows:
        if all(r.get(k) == v for k, v in kw.items()):
            return r
    return None


def load_compare(path=None):
    """benchmarks/results/compare_revisions.json (written by python -m benchmarks.compare_revisions), or None."""
    path = Path(path) if path else ROOT / "benchmarks" / "results" / "compare_revisions.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


FAST_ARG = "jaxship.simulate backend=fast, ship as a jit argument"


def bj_ratio_rows(rows, impl=FAST):
    """[(dtype, devices, B, sn_row, bj_row, bj/sn)] for every size measured for both ships."""
    out = []
    for r in rows:
        if r["impl"] != impl or r.get("ship") != BJ:
            continue
        sn = find(rows, impl=impl, ship=SN, dtype=r["dtype"], devices=r["devices"], B=r["B"])
        if sn:
            out.append((r["dtype"], r["devices"], r["B"], sn, r,
                        r["ship_steps_per_s"]["median"] / sn["ship_steps_per_s"]["median"]))
    return out


def bj_table(rows):
    pairs = [(p, "constant") for p in bj_ratio_rows(rows)] + [(p, "jit argument") for p in bj_ratio_rows(rows, FAST_ARG)]
    if not pairs:
        return []
    L = ["## Blanke & Jensen beside Son & Nomoto (million ship-steps per second)", "",
         f"The same rollout, B, steps, dtype and devices; {BJ} (Blanke & Jensen: 43 of its 135 terms non-zero, polynomial GZ, "
         f"heeled mass matrix solved per ship) against {SN} (Son & Nomoto). Target: B&J within 1.5x of S&N, "
         "i.e. a ratio >= 0.67. \"ship\": a constant of the compiled function (as in a Monte-Carlo run, whose "
         "unperturbed coefficients are known when it is traced, so the B&J fast form leaves out its zero terms), "
         "or a jit argument (every coefficient traced: all of B&J's 135 terms are evaluated).", "",
         "| ship | dtype | devices | B | steps | S&N | B&J | B&J / S&N |",
         "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (d, n, B, sn, bj, ratio), given in pairs:
        L.append(f"| {given} | {d} | {n} | {B:,} | {bj['steps']} | {fmt_rate(sn['ship_steps_per_s'], digits=3)} | "
                 f"{fmt_rate(bj['ship_steps_per_s'], digits=3)} | {ratio:.2f} |")
    L.append("")
    return L


# The architecture change of issue 21 (registry, one scan, one batching, split losses) against the
# commit before it, the whole old package in the same process (compare_revisions' package mode).
ARCHITECTURE_COMPARE = ROOT / "benchmarks" / "results" / "compare_revisions_823c71f.json"


def compare_section(path=None, title=None, old_label="old fast.py"):
    """Old code against the one rollout, from compare_revisions.json (same process, interleaved)."""
    c = load_compare(path)
    if not c:
        return []
    title = title or f"## The removed fast.py ({c['revision']}) against the one rollout"
    source = (f"The old fast.py imported against {c['old_dependencies']}." if old_label == "old fast.py"
              else f"The old side: {c['old_dependencies']}.")
    L = [title, "",
         f"`{c['command'].strip()}` on {c['date']}: one process, old and new interleaved (shuffled each repetition), "
         f"medians of {c['reps']['latency']} (B = 1), {c['reps']['throughput']} (throughput) and "
         f"{c['reps']['gradient']} (gradient) runs; load average {c['load_average_start'][0]:.1f} -> "
         f"{c['load_average_end'][0]:.1f}. {source}", "",
         f"| measurement | {old_label} | simulate | new / old |", "| --- | --- | --- | --- |"]
    lat = c["latency"]
    labels = (("final_state", "600 s trial, final state: `fast.final_state` / `simulate(save=\"final\", backend=\"fast\")`"),
              ("simulate", "600 s trial with the trajectory: `fast.simulate` / `simulate(backend=\"fast\")`"))
    if old_label != "old fast.py":   # the same simulate call on both sides
        labels = (("final_state", "600 s trial, final state: `simulate(save=\"final\", backend=\"fast\")`"),
                  ("simulate", "600 s trial with the trajectory: `simulate(backend=\"fast\")`"))
    for what, label in labels:
        r = lat[what]
        L.append(f"| {label} | {fmt_time(r['old'])} | {fmt_time(r['new'])} | {r['ratio_new_to_old']:.3f} |")
    for r in c["throughput"]:
        L.append(f"| B = 10^4 x {r['steps']} steps, {r['dtype']}, {r['devices']} device(s), M ship-steps/s | "
                 f"{r['old']['ship_steps_per_s'] / 1e6:.2f} | {r['new']['ship_steps_per_s'] / 1e6:.2f} | "
                 f"{r['ratio_new_to_old']:.3f} |")
    g = c["gradient"]
    L.append(f"| forward loss ({g['n_coefficients']} coefficients, trajectory) | {fmt_time(g['old']['forward'])} | "
             f"{fmt_time(g['new']['forward'])} | {g['new']['forward']['median'] / g['old']['forward']['median']:.3f} |")
    L.append(f"| gradient, `adjoint=\"parallel\"` | {fmt_time(g['old']['grad_parallel'])} | "
             f"{fmt_time(g['new']['grad_parallel'])} | "
             f"{g['new']['grad_parallel']['median'] / g['old']['grad_parallel']['median']:.3f} |")
    L.append(f"| gradient / forward (medians; fastest runs) | {g['old']['ratio_grad_to_forward']:.2f}; "
             f"{g['old']['ratio_grad_to_forward_min']:.2f} | {g['new']['ratio_grad_to_forward']:.2f}; "
             f"{g['new']['ratio_grad_to_forward_min']:.2f} | |")
    L += ["", f"Old and new agree: final states to {lat['final_state']['max_abs_diff']:.1e} (absolute), gradients to "
          f"{g['grad_max_rel_diff_old_new']:.1e} (relative).", ""]
    return L


def one_rollout_targets(res, rows, per_step):
    """The targets of the one-rollout issue (fast.py removed): latency against the old fast.final_state
    (from compare_revisions.json), gradient/forward with the parallel adjoint, x NumPy per-step, B&J/S&N."""
    L = ["## Targets (one rollout, fast.py removed)", "", "| target | measured | |", "| --- | --- | --- |"]
    cmp_ = load_compare()
    if cmp_ and "latency" in cmp_:
        lat = cmp_["latency"]
        r = lat.get("final_state", {}).get("ratio_new_to_old")
        if r is not None:
            L.append(f"| one 600 s trial no more than 10% above the old `fast.final_state` ({cmp_['revision']}) | "
                     f"{r:.3f}x ({lat['final_state']['new']['median'] * 1e3:.2f} ms against "
                     f"{lat['final_state']['old']['median'] * 1e3:.2f} ms; compare_revisions.json, {cmp_['date']}) | "
                     f"{'met' if r <= 1.10 else 'missed'} |")
    g = res.get("gradients", {})
    rp = g.get("grad reverse (parallel linearisation)", {}).get("ratio_to_forward")
    if rp is not None:
        L.append(f"| gradient with `adjoint=\"parallel\"` at most 2x a forward run ({g['n_coefficients']} "
                 f"coefficients, trajectory loss) | {rp:.2f}x | {'met' if rp <= 2 else 'missed'} |")
    ndev = max((r["devices"] for r in rows), default=1)
    r = find(rows, impl=FAST, ship=SN, dtype="float64", devices=ndev, B=10_000)
    if r and per_step:
        x = r["ship_steps_per_s"]["median"] / per_step
        L.append(f"| float64, B = 10^4, {ndev} devices at least 800x the NumPy per-step loop | {x:,.0f}x "
                 f"({r['ship_steps_per_s']['median'] / 1e6:.2f} M ship-steps/s against {per_step:,.0f} steps/s) | "
                 f"{'met' if x >= 800 else 'missed'} |")
    pairs = [p for p in bj_ratio_rows(rows) if p[2] == 10_000]
    for d, n, B, sn, bj, ratio in pairs:
        L.append(f"| {BJ} within 1.5x of {SN} ({d}, {n} device(s), B = 10^4) | B&J / S&N = {ratio:.2f} | "
                 f"{'met' if ratio >= 1 / 1.5 else 'missed'} |")
    L.append("")
    return L


def cli_section(path=None):
    """Warm CLI commands, from cli_startup.json (written by python -m benchmarks.cli_startup --out ...)."""
    path = Path(path) if path else ROOT / "benchmarks" / "results" / "cli_startup.json"
    if not path.exists():
        return []
    c = json.loads(path.read_text())
    L = ["## CLI start-up (a repeated command, warm compilation cache)", "",
         f"`python -m benchmarks.cli_startup --repeats {c['repeats']} --out {path.relative_to(ROOT)}`"
         f" ({c.get('date', '')}, load average {c['load_average']:.2f}): each command once into a fresh cache "
         f"(cold), then {c['repeats']} more times (warm); medians of the wall time, with the interpreter and "
         f"`import jax` measured the same way in the same run, round robin. Targets: a warm `manoeuvre sr108 turning` "
         f"<= 2 s on 2 cores; every warm command <= 2.5x `import jax` (issue 23, minima of 3).", "",
         "| command | warm wall (median) | min-max | / import jax (medians) | / import jax (minima) | cold |",
         "| --- | --- | --- | --- | --- | --- |"]
    for name, r in c["rows"].items():
        cold = f"{r['cold_s']:.2f} s" if "cold_s" in r else ""
        low = f"{r['min_ratio_to_import_jax']:.2f}x" if "min_ratio_to_import_jax" in r else ""
        L.append(f"| `{name}` | {r['median_s']:.2f} s | {min(r['warm_s']):.2f}-{max(r['warm_s']):.2f} s | "
                 f"{r['ratio_to_import_jax']:.2f}x | {low} | {cold} |")
    L.append("")
    return L


def single_trial_section(path=None):
    """One ship, one trial, against numba, from single_trial.json (python -m benchmarks.single_trial)."""
    path = Path(path) if path else ROOT / "benchmarks" / "results" / "single_trial.json"
    if not path.exists():
        return []
    t = json.loads(path.read_text())
    env = t["environment"]
    off = t.get("without_option", {}).get("cases", {})
    L = ["## One trial, one ship: against numba (issue 23)", "",
         f"`{t['command']}` ({env['date']}, load average {env['load_average_start'][0]:.1f} at start, "
         f"{env.get('load_average_end', [float('nan')])[0]:.1f} at end; {env['processor']}). 600 s, "
         f"{t['steps']} RK4 steps of {t['dt']} s, float64, one ship, held rudder 10 deg; jaxship.simulate with the "
         f"ship as a jit argument (what a call of simulate compiles). numba {t.get('numba') or '(not installed)'}: "
         f"tests/mss_container.py (MSS container.m) under numba.njit, on sr108-mss (final states agree to "
         f"{t.get('numba_max_rel_diff_final') or float('nan'):.1e} relative). All cases alternate in one process, "
         f"{t['reps']} repetitions; minima of the wall time (this process's CPU time, median, in brackets). 'Loop option off': "
         f"the same in a child process with JAXSHIP_XLA_LOOPS=0 (XLA's default: the loop runs kernel by kernel).",
         "", f"jaxship.xla_options: {t['xla_options']['reason']}.", "",
         "| case | wall min | (CPU median) | loop option off | fused kernels in the loop body | one-kernel loop |",
         "| --- | --- | --- | --- | --- | --- |"]
    for k, v in t["cases"].items():
        o = off.get(k)
        c = t["compiled"].get(k, {})
        ko = t.get("without_option", {}).get("compiled", {}).get(k, {})
        L.append(f"| {k} | {v['wall_min_ms']:.2f} ms | ({v['cpu_median_ms']:.2f} ms) | "
                 f"{'' if o is None else format(o['wall_min_ms'], '.2f') + ' ms'} | "
                 f"{c.get('kernels_per_step', '')}{' (' + str(ko['kernels_per_step']) + ' off)' if ko else ''} | "
                 f"{c.get('one_kernel_loop', '')} |")
    census = {k: v.get("kernel_census") for k, v in t["compiled"].items() if k.endswith("final") and v.get("kernel_census")}
    if census:
        L += ["", "What splits a step into many kernels (the fused kernels of the loop body, final state, by what "
              "each contains; benchmarks.single_trial.kernel_census; 4 RK4 stages a step): "
              + "; ".join(f"{k.split()[0]}: " + ", ".join(f"{n} {lab}" for lab, n in sorted(c.items(), key=lambda i: -i[1]))
                          for k, c in census.items())
              + ". XLA's CPU fusion ends a kernel at each of these. With the loop compiled as one kernel "
              "(jaxship.xla_options) they are calls inside one function, and the count no longer costs a dispatch "
              "each."]
    L += ["", "Ratios of the wall minima (the process's CPU time above exceeds the wall time in some cases: other "
              "threads of the process run too, so it is not the cleaner measure here):", "",
          "| ratio | wall minima | target |", "| --- | --- | --- |"]
    targets = {"sr108-mss final / numba": "<= 2", "sr108-mss trajectory / numba": "<= 2.6",
               "kvlcc2-bj / sr108-mss (final)": "<= 1.5", "kvlcc2-mmg / sr108-mss (final)": "<= 1.5",
               "kvlcc2-bj / sr108-mss (trajectory)": "<= 1.5", "kvlcc2-mmg / sr108-mss (trajectory)": "<= 1.5",
               "sr108-mss trajectory / final": "<= 1.3"}
    for k, v in t["ratios_wall_min"].items():
        L.append(f"| {k} | {v:.2f} | {targets.get(k, '')} |")
    lev = t.get("levers", {})
    if lev:
        unroll = {k: v for k, v in lev.items() if k.startswith("bare scan")}
        undone = {k: v for k, v in lev.items() if not k.startswith("bare scan")}
        L += ["", "Levers, same run (wall minima):", "",
              "- `lax.scan(unroll=k)` on a bare scan of the same stacked step (sr108-mss, final state): "
              + ", ".join(f"{k.split()[-1]} {v['wall_min_ms']:.2f} ms" for k, v in unroll.items()) + ".",
              "- each kept change undone alone (final state; against the table's row for the same ship): "
              + "; ".join(f"{k} {v['wall_min_ms']:.2f} ms" for k, v in undone.items()) + "."]
    L.append("")
    return L


def render(res: dict) -> str:
    env = res["environment"]
    L = ["# Benchmarks", "",
         f"Generated by `benchmarks/render.py` from `benchmarks/results/benchmarks.json`, written by "
         f"`{res['command']}` on {env['date']} ({res['config']['mode']} mode, total {res.get('total_wall_s', 0):.0f} s).",
         "",
         f"Machine: {env['processor']}, {env['cpu_count']} CPU cores, JAX {env['jax']} with "
         f"{len(env['devices'])} host devices (`{env['xla_flags']}`). Load average at start "
         f"{env['load_average_start'][0]:.1f}, at end {env.get('load_average_end', [float('nan')])[0]:.1f}.",
         TARGETS]

    base = res.get("baselines", {})
    rows = res.get("throughput", [])
    per_step = base.get("numpy_per_step", {}).get("steps_per_s", {}).get("median")

    L += one_rollout_targets(res, rows, per_step)

    # targets
    L += ["## Earlier targets (the first optimisation round)", "", "| target | reached | |", "| --- | --- | --- |"]
    ndev = max((r["devices"] for r in rows), default=1)
    for dtype, goal in (("float64", 20e6), ("float32", 40e6)):
        r = find(rows, impl=FAST, ship=SN, dtype=dtype, devices=ndev, B=10_000)
        if r:
            v = r["ship_steps_per_s"]["median"]
            extra = f", {v / per_step:,.0f}x the NumPy per-step loop" if per_step and dtype == "float64" else ""
            L.append(f"| B = 10^4 {dtype}, {ndev} devices >= {goal / 1e6:.0f} M ship-steps/s | {v / 1e6:.2f} M{extra} | "
                     f"{'met' if v >= goal else 'missed'} |")
    if per_step:
        L.append(f"| ... that is >= 2,500x the NumPy per-step loop ({per_step:,.0f} steps/s) | see above | |")
    lat = res.get("latency", {})
    one = lat.get(LAT_TRAJ)
    if one:
        best = min((v for k, v in lat.items() if isinstance(v, dict) and "time" in v and "backend=fast" in k),
                   key=lambda v: v["time"]["median"])
        L.append(f"| one 600 s trial (6000 steps) <= 3 ms after compilation | {one['time']['median'] * 1e3:.1f} ms with "
                 f"the trajectory, best variant {best['time']['median'] * 1e3:.1f} ms | "
                 f"{'met' if best['time']['median'] <= 3e-3 else 'missed'} |")
        L.append(f"| compile of the rollout <= 5 s | {one['compile']['total_s']:.2f} s | "
                 f"{'met' if one['compile']['total_s'] <= 5 else 'missed'} |")
    g = res.get("gradients", {})
    if g:
        rr = g["grad reverse (checkpointed scan)"]["ratio_to_forward"]
        rf = g["grad forward (jacfwd of loss)"]["ratio_to_forward"]
        rj = g["jacobian jacfwd (batched JVPs)"]["ratio_to_forward"]
        rp = g.get("grad reverse (parallel linearisation)", {}).get("ratio_to_forward", float("inf"))
        best = min(rr, rf, rp)
        par = f"{rp:.1f}x reverse with `adjoint=\"parallel\"`, " if rp < float("inf") else ""
        L.append(f"| gradient of a trajectory loss, {g['n_coefficients']} coefficients, <= 5x forward | "
                 f"{par}{rr:.1f}x reverse through the scan, {rf:.1f}x forward mode | {'met' if best <= 5 else 'missed'} |")
        L.append(f"| residual jacobian ({g['n_coefficients']} coefficients) <= 15x forward | {rj:.1f}x | "
                 f"{'met' if rj <= 15 else 'missed'} |")
    mem = res.get("mc_memory", {})
    if "peak_rss_gib" in mem:
        L.append(f"| {mem['n']:,}-sample Monte-Carlo of final states < 4 GiB resident | {mem['peak_rss_gib']:.2f} GiB peak RSS | "
                 f"{'met' if mem['peak_rss_gib'] < 4 and mem['n'] >= 1_000_000 else ('met at this n' if mem['peak_rss_gib'] < 4 else 'missed')} |")
    L.append("")

    # throughput
    if rows:
        L += ["## Throughput (million ship-steps per second)", "",
              "`jaxship.simulate(..., save=\"final\", backend=\"fast\")` on sr108-mss (Son & Nomoto), final state only "
              "(nothing stored per step), inputs donated. "
              "Steps per run shrink as B grows so each run is about the same work.", "",
              "| B | steps | " + " | ".join(f"{d} {n} dev" for d in ("float64", "float32") for n in sorted({r['devices'] for r in rows if r['impl'] == FAST and r.get('ship', SN) == SN})) + " |",
              "| --- | --- |" + " --- |" * (2 * len({r['devices'] for r in rows if r['impl'] == FAST and r.get('ship', SN) == SN}))]
        devs = sorted({r["devices"] for r in rows if r["impl"] == FAST and r.get("ship", SN) == SN})
        for B in sorted({r["B"] for r in rows if r["impl"] == FAST and r.get("ship", SN) == SN}):
            cells = []
            steps = None
            for d in ("float64", "float32"):
                for n in devs:
                    r = find(rows, impl=FAST, ship=SN, dtype=d, devices=n, B=B)
                    cells.append(fmt_rate(r["ship_steps_per_s"], digits=3) if r else "-")
                    steps = steps or (r["steps"] if r else None)
            L.append(f"| {B:,} | {steps} | " + " | ".join(cells) + " |")
        L.append("")
        L += ["| implementation | B | steps | M ship-steps/s | compile s |", "| --- | --- | --- | --- | --- |"]
        r = find(rows, impl=READABLE)
        if r:
            L.append(f"| jaxship.simulate backend=\"readable\" (jax.vmap of one ship), float64, 1 device | {r['B']:,} | {r['steps']} | "
                     f"{fmt_rate(r['ship_steps_per_s'], digits=3)} | {r['compile']['total_s']:.2f} |")
        r = find(rows, impl=FAST, ship=SN, dtype="float64", devices=1, B=10_000)
        if r:
            L.append(f"| jaxship.simulate backend=\"fast\", float64, 1 device | {r['B']:,} | {r['steps']} | {fmt_rate(r['ship_steps_per_s'], digits=3)} | "
                     f"{r['compile']['total_s']:.2f} |")
        L.append("")

    L += bj_table(rows)
    L += compare_section()
    L += compare_section(ARCHITECTURE_COMPARE, "## The architecture change (issue 21) against the commit before it",
                         old_label="823c71f (jaxship_823c71f.simulate)")
    L += single_trial_section()
    L += cli_section()

    if base:
        L += ["## Baselines (same model, same inputs, same run)", "", "| baseline | measured | agrees to |", "| --- | --- | --- |"]
        b = base["numpy_per_step"]
        L.append(f"| NumPy per-step RK4 loop, {b['source']} | {fmt_rate(b['steps_per_s'], 1, 0)} steps/s | "
                 f"{b['max_rel_diff_vs_fast']:.1e} relative (final state) |")
        b = base["numpy_batch"]
        L.append(f"| NumPy vectorised over B = {b['B']:,} ({b['source']}) | {fmt_rate(b['ship_steps_per_s'], 1e6, 3)} M ship-steps/s | |")
        b = base["scipy_solve_ivp"]
        L.append(f"| scipy solve_ivp {b['method']}, one {b['duration_s']:.0f} s trial | {fmt_time(b['time'], 1, 's', 3)} "
                 f"({b['rhs_evaluations']} RHS evaluations) | heading {b['heading_diff_vs_rk4_deg']:.1e} deg from RK4 dt 0.1 |")
        L.append("")
        if rows and per_step:
            L += ["Ratios in this run (medians):", ""]
            for d, n in (("float64", 1), ("float64", ndev), ("float32", ndev)):
                r = find(rows, impl=FAST, ship=SN, dtype=d, devices=n, B=10_000)
                if r:
                    v = r["ship_steps_per_s"]["median"]
                    L.append(f"- simulate backend=fast B = 10^4 {d} {n} device(s): {v / per_step:,.0f}x the NumPy per-step loop, "
                             f"{v / base['numpy_batch']['ship_steps_per_s']['median']:.1f}x vectorised NumPy.")
            r = find(rows, impl=READABLE)
            f1 = find(rows, impl=FAST, ship=SN, dtype="float64", devices=1, B=10_000)
            if r and f1:
                L.append(f"- backend=fast vs backend=readable (float64, 1 device, B = 10^4): "
                         f"{f1['ship_steps_per_s']['median'] / r['ship_steps_per_s']['median']:.1f}x.")
            if one:
                L.append(f"- One 600 s trial: scipy solve_ivp {base['scipy_solve_ivp']['time']['median'] * 1e3:.0f} ms, "
                         f"NumPy per-step {6000 / per_step * 1e3:.0f} ms, jaxship.simulate {one['time']['median'] * 1e3:.1f} ms.")
            L.append("")

    if lat:
        L += ["## One trial: latency after compilation, and compile time", "",
              "| rollout (600 s, 6000 RK4 steps, float64, B = 1) | run | trace+lower s | compile s |", "| --- | --- | --- | --- |"]
        for k, v in lat.items():
            if isinstance(v, dict) and "time" in v:
                L.append(f"| {k} | {fmt_time(v['time'])} | {v['compile']['trace_lower_s']:.2f} | {v['compile']['compile_s']:.2f} |")
        kp = lat.get("kernels_per_step", {})
        if kp and one:
            L.append("")
            L.append(f"Kernels (fusions, loops) per iteration of the compiled while bodies of simulate(save='final', backend='fast'): "
                     f"{', '.join(f'{v}' for v in kp.values())}. At B = 1 each step is a chain of small kernels, "
                     f"so the per-step time ({lat[LAT_FINAL]['time']['median'] / 6000 * 1e6:.1f} us) is kernel "
                     f"dispatch, not arithmetic (one step is about 1,400 elementwise operations).")
        L.append("")

    if g:
        L += [f"## Gradients ({g['n_coefficients']} coefficients, {g['steps']}-step trial, {g['n_residuals']:,} residuals)", "",
              "| computation | run | ratio to forward | compile s |", "| --- | --- | --- | --- |"]
        for k, v in g.items():
            if isinstance(v, dict) and "time" in v:
                ratio = f"{v['ratio_to_forward']:.1f}x" if "ratio_to_forward" in v else "1"
                L.append(f"| {k} | {fmt_time(v['time'])} | {ratio} | {v['compile']['total_s']:.2f} |")
        L.append(f"\nReverse and forward-mode gradients agree to {g['reverse_vs_forward_grad_max_rel_diff']:.1e} (relative).")
        kp = g.get("kernels_per_step", {})
        if kp:
            L.append("Kernels per iteration of the compiled while bodies (forward / reverse / jacobian): "
                     + "; ".join(f"{k}: {sorted(v.values())}" for k, v in kp.items()) + ".")
        L.append("")

    mc = res.get("montecarlo", {})
    if mc:
        L += ["## Monte-Carlo", "",
              f"jaxship.montecarlo.run, {mc['n']:,} samples (N_r, Y_v, A_R and u0 perturbed), final state of a "
              f"{mc['steps_per_sample'] * res['dt']:.0f} s trial, chunks of {mc['chunk']:,} over {mc['devices']} devices: "
              f"**{fmt_rate(mc['samples_per_s'], 1e3, 1)} thousand samples/s** "
              f"({fmt_rate(mc['ship_steps_per_s'], 1e6, 2)} M ship-steps/s; first chunk with compilation "
              f"{mc['first_chunk_s_incl_compile']:.1f} s).", ""]
    if "peak_rss_gib" in mem:
        L += [f"Memory: `{mem['command']}` ran {mem['n']:,} samples ({mem['steps']} steps each) in "
              f"{mem['wall_s_incl_compile']:.1f} s with a peak resident set of **{mem['peak_rss_gib']:.2f} GiB** "
              f"({mem['rss_after_import_gib']:.2f} GiB after importing; results {mem['result_arrays_gib'] * 1024:.0f} MiB)."
              + (f" Note: {mem['note']}." if mem.get("note") else ""), ""]
    elif mem:
        L += [f"Memory run failed: {mem.get('error', '')[:500]}", ""]

    cost = res.get("cost", {})
    if cost:
        L += ["## What bounds the batched rollout", "",
              "| model | jaxpr ops / derivative | transcendentals / derivative | compiled flops / ship-step | "
              "compiled transcendentals / ship-step | compiled bytes / ship-step |", "| --- | --- | --- | --- | --- | --- |"]
        for name in [k for k in ("readable", "fast", "fast " + BJ) if k in cost]:
            c = cost[name]
            j = c["jaxpr_per_derivative"]
            L.append(f"| {name} | {j['elementwise_ops']} | {j['transcendentals']} (+{j['divides']} div) | "
                     f"{c['compiled_flops_per_ship_step']:.0f} | {c['compiled_transcendentals_per_ship_step']:.0f} | "
                     f"{c['compiled_bytes_per_ship_step']:.0f} |")
        mm = cost.get("matmul_f64_gflops")
        f64 = find(rows, impl=FAST, ship=SN, dtype="float64", devices=ndev, B=10_000)
        if mm and f64:
            c = cost["fast"]
            per_step = c["compiled_flops_per_ship_step"]
            useful = 4 * c["jaxpr_per_derivative"]["elementwise_ops"] + 40
            v = f64["ship_steps_per_s"]["median"]
            L += ["", f"A float64 {mm['n']}x{mm['n']} matmul ran at {mm['gflops']:.0f} GFLOP/s in this run. "
                  f"The fast rollout at B = 10^4 ({ndev} devices) executed about {per_step * v / 1e9:.1f} GFLOP/s of compiled "
                  f"flops (about {per_step:.0f} per ship-step, the compiled RK4 step simulate's scan runs, from "
                  f"XLA's cost analysis, which counts the work its fusion duplicates) and {useful * v / 1e9:.1f} GFLOP/s of "
                  f"the model's own arithmetic (about {useful} operations per step in the jaxpr), "
                  f"{useful * v / 1e9 / mm['gflops'] * 100:.1f}% of the matmul rate."]
        if cost.get("note"):
            L.append(f"\n({cost['note']}.)")
        L.append("")

    L += reading(res, rows, lat, g, cost, ndev)

    fit = res.get("fit", {})
    if fit:
        L += ["## Standard SR108 fit", ""]
        if "fit_s_after_compilation" in fit:
            L.append(f"{fit['n_free']} coefficients, {fit['iterations']} iterations ({fit['status']}): "
                     f"{fit['fit_s_after_compilation']:.1f} s after compilation, plus "
                     f"{fit['compile_plus_first_jacobian_s']:.1f} s compilation and first jacobian. "
                     f"Source: {fit['source']}; command `{fit['command']}`, file written {fit['file_mtime']}.")
        else:
            L.append(fit.get("note", fit.get("error", "")))
        L.append("")
    L += [ROUND_2]
    L.append("Regenerate: `python -m benchmarks` (full, under 10 min on 2 cores) or `python -m benchmarks --quick`; "
             "re-render only: `python -m benchmarks.render`.")
    return "\n".join(L) + "\n"


ROUND_2 = """## Optimisation round 2: what was tried

(History. `jaxship/fast.py` has since been removed: its physics is the Son &
Nomoto fast form in `jaxship/models/son_nomoto.py`, its rollout is
`jaxship.simulate(..., backend="fast")`. The names below are the old ones. The
options `unroll=`, `stage_loop=` and `block=` went with it and are no longer
benchmarked: as recorded below, each measured slower than or equal to the
default. `python -m benchmarks.compare_revisions` now compares the last
fast.py (git revision 066a18a of this repository, the script's default) with the one rollout.)

Before/after in one process on the same (quiet, load average 0.9-1.3) machine,
`python -m benchmarks.compare_revisions 9f75d6c` (9f75d6c: the fast.py measured
in the previous full run), medians of 7 (B = 1: 9) runs:

| | before | after |
| --- | --- | --- |
| float64, B = 10^4, 1 device | 4.29 M ship-steps/s | 7.83 M |
| float64, B = 10^4, 2 devices | 6.48 M | 14.44 M |
| float32, B = 10^4, 1 device | 7.62 M | 15.70 M |
| float32, B = 10^4, 2 devices | 13.82 M | 29.50 M |
| one 600 s trial, final_state | 23.70 ms | 12.91 ms |
| one 600 s trial, simulate (trajectory) | 47.94 ms | 21.47 ms |

Kept (each measured on its own first, same session):

- `fast.sincos` (Cody-Waite reduction by pi/2, fdlibm polynomials, within 1 ulp)
  for every sin/cos in the step. XLA's CPU sin and cos are scalar library calls:
  about 10 and 7 ns per float64 element against 0.16 ns for a multiply-add and
  2.3 ns for the polynomial sin + cos pair (a 1000-fold fori_loop over 10^4
  elements). float64 B = 10^4, 1 device: 4.2 -> 7.5 M ship-steps/s.
- The stacked state: the scan carries one (10, ...) array and each RK4 stage
  stacks its derivative, stages inline. B = 1: 62 fusions per step instead of
  11 + 4 x 29, 23.8 -> 13.1 ms per trial (final state) and 61.7 -> 21.5 ms
  with the trajectory; batched float64 about +10% per CPU-second.
- `fast.simulate(..., adjoint="parallel")`, a custom reverse rule: batched
  step Jacobians of all steps (10 JVPs of one step on a batch of 6000
  states), a 10x10 adjoint recursion, one batched VJP for the coefficients.
  The 64-coefficient gradient in this session: 212 ms through the scan, 44 ms
  parallel, forward 20 ms.

Tried and not kept:

- XLA flags (one subprocess each): `--xla_cpu_prefer_vector_width=512`,
  `--xla_cpu_use_thunk_runtime=false`, `--xla_cpu_enable_fast_math=true` were
  within noise (float64 B = 10^4 1 device 4.4-4.8 against 4.6 M, B = 1
  22-26 ms against 22.4 ms); `--xla_cpu_use_fusion_emitters=false` was slower
  (4.0 / 7.0 M float64 / float32). `--xla_cpu_use_multi_output_fusion` and
  `--xla_cpu_small_while_loop_byte_threshold` are not flags of this jaxlib
  (the process aborts).
- `unroll` 2, 4, 8 of the stacked scan at B = 1: 13.2, 13.2, 15.8 ms against
  12.5 ms (kernels per iteration grow linearly; nothing fuses across steps).
  Recording the trajectory in chunks of K steps per iteration (one write of K
  rows): 19.4-26.5 ms against 20.7 ms for K = 1.
- The 4-iteration stage loop with the stacked state: B = 10^4 float64 1.7 M
  against 4.9 M inline (dynamic indexing of the stage coefficients).
- Stopping XLA's duplication of shared subexpressions: `lax.optimization_barrier`
  is removed by the CPU pipeline (none left in the compiled HLO, no change);
  materialising sd/cd, F_N or the monomials by dividing by a run-time 1.0 cut
  compiled flops from 5008 to 4470-4700 per step, but throughput stayed within
  noise and B = 1 got slower (70-126 kernels per step). Lateral accelerations
  as a (3, 14) x (14, B) dot: 3.1 against 4.5 M ship-steps per CPU-second; as
  one broadcast (3, B) expression: 5608 compiled flops per step against 5008,
  4.1 against 4.5 M per CPU-second.
- The parallel adjoint also runs in float32 (checked against the scan's
  gradient by hand, not in the timed runs).
- Cache blocking of B = 10^4 (blocks of 1000-5000 ships): within noise.
- Gradient variants: reverse through the scan without checkpoint 827 ms
  (checkpointed 218 ms), jacfwd of the loss 247-366 ms.

What now bounds the missed targets (measured above and in this run):

- One trial: about 62 fusions (+4 stacking concatenations) per step at about
  30 ns each; XLA CPU cuts a fusion at each sqrt, rsqrt and division with
  several users and emits one kernel per fusion output, about 15 per stage.
  3 ms would need <= ~15 kernels per step. Recording the trajectory adds about
  8 ms (1.3 us per step for one dynamic-update-slice kernel; not explained).
- Batched: XLA executes about 3x the written arithmetic (compiled flops per
  step, 4362 in the full run, against about 1,450 elementwise operations written), at about 24
  GFLOP/s per core; 20 M float64 ship-steps/s on 2 cores would need the step
  to run without that duplication.
"""


def reading(res, rows, lat, g, cost, ndev):
    """Derived figures: what each measurement says about its bound (all from this JSON)."""
    L = ["## Reading the numbers", ""]
    ff = lat.get(LAT_FINAL) if lat else None
    kp = (lat or {}).get("kernels_per_step", {})
    if ff and kp:
        per_step = ff["time"]["median"] / 6000
        # inline RK4 stages: one loop body per step (a nested 4-iteration stage loop would run its body 4 times)
        kernels = sum(kp.values()) if len(kp) == 1 else sum(kp.values()) + 3 * max(kp.values())
        L.append(f"- One ship (B = 1): {per_step * 1e6:.1f} us per RK4 step. The compiled loop body launches "
                 f"{sorted(kp.values())} kernels per step (fusions; the concatenations that stack each stage's "
                 f"derivative come on top), so about {per_step / kernels * 1e9:.0f} ns per kernel: dispatch, not "
                 f"arithmetic (about 1,400 elementwise operations per step), bounds single-trial latency. XLA's CPU backend "
                 f"emits one kernel per output of a fusion (it does not fuse siblings with several outputs) and "
                 f"cuts fusions at each sqrt, rsqrt and division with several users, about 15 kernels per stage.")
    for d in ("float64", "float32"):
        one = find(rows, impl=FAST, ship=SN, dtype=d, devices=1, B=10_000)
        two = find(rows, impl=FAST, ship=SN, dtype=d, devices=ndev, B=10_000)
        if one and two and ndev > 1:
            L.append(f"- {d}, B = 10^4: {ndev} devices give {two['ship_steps_per_s']['median'] / one['ship_steps_per_s']['median']:.2f}x "
                     f"one device in this run ({ndev} devices use {ndev} cores; the load average says how much of them "
                     f"was free to this run).")
    for d in ("float64", "float32"):
        one = find(rows, impl=FAST, ship=SN, dtype=d, devices=1, B=10_000)
        if one and one["time"].get("cpu_median"):
            cpu_rate = one["B"] * one["steps"] / one["time"]["cpu_median"]
            wall_rate = one["ship_steps_per_s"]["median"]
            why = (f"the process waited for a core about {1 - cpu_rate / wall_rate:.0%} of the time"
                   if cpu_rate > wall_rate * 1.05 else
                   f"on average {wall_rate / cpu_rate:.2f} cores were busy: XLA splits large loop fusions over "
                   f"threads even on one device" if wall_rate > cpu_rate * 1.05 else "one core, fully used")
            L.append(f"- CPU time: {d}, B = 10^4, 1 device ran at {wall_rate / 1e6:.2f} M ship-steps/s "
                     f"of wall time and {cpu_rate / 1e6:.2f} M per second of this process's CPU time: {why}.")
    a = find(rows, impl=FAST, ship=SN, dtype="float32", devices=1, B=10_000)
    b = find(rows, impl=FAST, ship=SN, dtype="float64", devices=1, B=10_000)
    if a and b:
        L.append(f"- float32 is {a['ship_steps_per_s']['median'] / b['ship_steps_per_s']['median']:.2f}x float64 "
                 f"(B = 10^4, 1 device): twice the SIMD lanes.")
    if cost and "compiled_flops_per_derivative" in cost.get("fast", {}):
        c = cost["fast"]
        j = c["jaxpr_per_derivative"]["elementwise_ops"]
        L.append(f"- Fusion duplication: one compiled fast derivative executes {c['compiled_flops_per_derivative']:.0f} flops "
                 f"and {c['compiled_transcendentals_per_derivative']:.0f} transcendentals for {j} elementwise operations and "
                 f"{c['jaxpr_per_derivative']['transcendentals']} transcendentals written in the model: XLA recomputes shared "
                 f"subexpressions inside each output's fusion ({c['compiled_flops_per_ship_step']:.0f} flops per "
                 f"compiled step, against about {4 * j + 80} written).")
    if g:
        L.append(f"- Gradients through the scan at B = 1 are bounded like the forward pass, by kernels per step: "
                 f"reverse mode re-runs each step (checkpoint) and then its transpose, one small kernel at a time; "
                 f"forward mode carries {g['n_coefficients']} tangents through the same kernels. "
                 f"`adjoint=\"parallel\"` avoids the sequential transpose: the forward pass stores the states, then "
                 f"the step Jacobians of all 6000 steps are 10 JVPs of one step on a batch of 6000 states (wide, "
                 f"vectorised), the adjoint recursion is one 10x10 matrix-vector product per step, and the "
                 f"coefficient gradient is one batched VJP"
                 + (f"; it agrees with the scan's gradient to {g['parallel_vs_scan_grad_max_rel_diff']:.1e} (relative)."
                    if "parallel_vs_scan_grad_max_rel_diff" in g else "."))
    L.append("")
    return L


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    src = Path(argv[0]) if argv else ROOT / "benchmarks" / "results" / "benchmarks.json"
    dst = Path(argv[1]) if len(argv) > 1 else ROOT / "docs" / "benchmarks.md"
    dst.write_text(render(json.loads(src.read_text())))
    print(f"wrote {dst}")


if __name__ == "__main__":
    main()
