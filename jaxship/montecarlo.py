"""Monte-Carlo: sample parameter sets and initial conditions, evaluate a user
function of a trajectory for each sample in chunks (optionally sharded over
devices), and keep results on disk per chunk so an interrupted run resumes.

    from jaxship import montecarlo as mc

    sampler = mc.Sampler(ship, x0,
                         params={"N_r": mc.Gaussian(0.1), "Y_v": mc.Uniform(0.2)},   # relative
                         state={"u": mc.Gaussian(0.3, relative=False)},              # absolute, m/s
                         seed=0)

    def final(ship, x0):            # one sample: scalar params, scalar State
        return jaxship.simulate(ship, x0, jaxship.Control(0.35, 80.0), dt=0.1, steps=600,
                                save="final", check=False)

    result = mc.run(final, sampler, n=1_000_000, chunk_size=20_000, out_dir="mc_run")
    result.outputs.psi   # (n,) NumPy;  result.samples["N_r"]  (n,)

Perturbations: Gaussian(s) draws theta0 (1 + s z), z ~ N(0, 1); Uniform(w)
draws theta0 (1 + w e), e ~ U(-1, 1); with relative=False the scale is in
the quantity's own units (theta0 + s z). Every model and every backend works: a
sample is evaluated through jaxship.simulate (backend "auto": the fast
backend, batched over the chunk by vmap). Sample i is drawn from
fold_in(PRNGKey(seed), i), so the samples do not depend on the chunk size,
on the devices, or on which chunks an earlier run finished.

Resuming: with out_dir, each chunk is written to chunk_NNNNNN.npz (atomically:
a temporary file then a rename) and a manifest.json records n, chunk size,
seed, the perturbations and the output structure. A rerun with the same
settings loads the finished chunks and computes only the rest; different
settings raise a ValueError naming the setting.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxship.state import STATE_FIELDS, State, as_state


@dataclass(frozen=True)
class Gaussian:
    scale: float
    relative: bool = True

    def draw(self, key, nominal):
        z = jax.random.normal(key, dtype=jnp.result_type(float))
        return nominal * (1.0 + self.scale * z) if self.relative else nominal + self.scale * z


@dataclass(frozen=True)
class Uniform:
    scale: float      # half width
    relative: bool = True

    def draw(self, key, nominal):
        e = jax.random.uniform(key, minval=-1.0, maxval=1.0, dtype=jnp.result_type(float))
        return nominal * (1.0 + self.scale * e) if self.relative else nominal + self.scale * e


def _describe(dist):
    return {"kind": type(dist).__name__, "scale": float(dist.scale), "relative": bool(dist.relative)}


class Sampler:
    """Seeded perturbations of named ship parameters and initial-state fields."""

    def __init__(self, ship, x0, params=None, state=None, seed=0):
        self.ship = ship
        self.x0 = as_state(x0)
        self.params = dict(params or {})
        self.state = dict(state or {})
        self.seed = int(seed)
        for name in self.params:
            if name not in ship.params:
                raise KeyError(f"Sampler: {name!r} is not a parameter of ship {ship.name!r}; see ship.names()")
        for name in self.state:
            if name not in STATE_FIELDS:
                raise KeyError(f"Sampler: {name!r} is not a state field; fields: {list(STATE_FIELDS)}")
        for name, dist in list(self.params.items()) + list(self.state.items()):
            if not isinstance(dist, (Gaussian, Uniform)):
                raise TypeError(f"Sampler: perturbation of {name!r} must be Gaussian(...) or Uniform(...), got {dist!r}")
        self.names = [f"param:{k}" for k in self.params] + [f"state:{k}" for k in self.state]

    def spec(self) -> dict:
        return {"seed": self.seed, "ship": self.ship.name,
                "params": {k: _describe(d) for k, d in self.params.items()},
                "state": {k: _describe(d) for k, d in self.state.items()}}

    def one(self, index):
        """Sample `index` (traceable): a dict of the drawn values, keyed as self.names."""
        key = jax.random.fold_in(jax.random.PRNGKey(self.seed), index)
        out = {}
        for j, (name, dist) in enumerate(self.params.items()):
            out[f"param:{name}"] = dist.draw(jax.random.fold_in(key, j), jnp.asarray(self.ship.params[name]))
        offset = len(self.params)
        for j, (name, dist) in enumerate(self.state.items()):
            out[f"state:{name}"] = dist.draw(jax.random.fold_in(key, offset + j), jnp.asarray(getattr(self.x0, name)))
        return out

    def apply(self, drawn):
        """(ship, x0) for one sample's drawn values."""
        ship = self.ship.replace(**{k[6:]: v for k, v in drawn.items() if k.startswith("param:")})
        fields = {name: jnp.asarray(getattr(self.x0, name), dtype=jnp.result_type(float)) for name in STATE_FIELDS}
        fields.update({k[6:]: v for k, v in drawn.items() if k.startswith("state:")})
        return ship, State(**fields)

    def draw(self, start, count):
        """Samples start .. start+count-1 as NumPy arrays (count,), keyed as self.names."""
        idx = jnp.arange(start, start + count)
        return {k: np.asarray(v) for k, v in jax.jit(jax.vmap(self.one))(idx).items()}


class DesignSampler(Sampler):
    """Samples given row by row: values = {"param:N_r": (n,), "state:u": (n,), ...}
    (e.g. a Saltelli design). `label` identifies the design in the manifest."""

    def __init__(self, ship, x0, values, label=""):
        super().__init__(ship, x0)
        self.values = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        for key in self.values:
            kind, _, name = key.partition(":")
            if (kind == "param" and name not in ship.params) or (kind == "state" and name not in STATE_FIELDS) \
                    or kind not in ("param", "state"):
                raise KeyError(f"DesignSampler: {key!r} must be 'param:<parameter>' or 'state:<field>'")
        self.names = list(self.values)
        self.label = label
        self.size = len(next(iter(self.values.values()))) if self.values else 0

    def spec(self) -> dict:
        import hashlib

        digest = hashlib.sha256(b"".join(np.ascontiguousarray(v).tobytes() for v in self.values.values()))
        return {"design": self.label, "names": self.names, "sha256": digest.hexdigest(), "ship": self.ship.name}

    def one(self, index):
        return {k: jnp.asarray(v)[index] for k, v in self.values.items()}


@dataclass
class Result:
    outputs: object           # the user function's pytree, each leaf with a leading axis of n
    samples: dict             # name ("param:N_r", "state:u") -> (n,) drawn values
    computed: list            # chunk indices computed by this call (the rest were loaded)
    n_chunks: int


def _mesh(devices):
    if devices is None or devices == "all":
        devices = jax.local_devices()
    elif isinstance(devices, int):
        devices = jax.local_devices()[:devices]
    return jax.sharding.Mesh(np.array(devices), ("batch",))


def batched(fn, sampler, devices=None):
    """jit(indices (B,) -> (drawn, outputs)): draw each sample and evaluate fn on it.

    The batch is split over `devices` (None: all local devices) with
    jax.shard_map; B must be a multiple of the device count.
    """
    def per_sample(i):
        drawn = sampler.one(i)
        ship, x0 = sampler.apply(drawn)
        return drawn, fn(ship, x0)

    vf = jax.vmap(per_sample)
    mesh = _mesh(devices)
    if mesh.size == 1:
        return jax.jit(vf)
    spec = jax.sharding.PartitionSpec("batch")
    return jax.jit(jax.shard_map(vf, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False))


def _manifest(sampler, n, chunk_size, out_struct, label):
    leaves, treedef = jax.tree.flatten(out_struct)
    return {"n": int(n), "chunk_size": int(chunk_size), "sampler": sampler.spec(), "label": label,
            "outputs": str(treedef), "output_shapes": [[list(l.shape), str(l.dtype)] for l in leaves],
            "dtype": str(jnp.result_type(float))}


def _check_manifest(path, want):
    have = json.loads(path.read_text())
    for key in want:
        if have.get(key) != want[key]:
            raise ValueError(
                f"{path}: existing Monte-Carlo run has {key} = {have.get(key)!r}, this run asks for "
                f"{want[key]!r}; use another out_dir or delete that one to start over")


def run(fn, sampler, n, chunk_size=10_000, out_dir=None, devices=None, on_chunk=None, max_chunks=None,
        label="", progress=False):
    """Evaluate fn(ship, x0) for samples 0 .. n-1 of sampler, chunk by chunk.

    fn sees ONE sample (scalar parameters, a State of scalars) and returns a
    pytree of arrays; it is vmapped over the chunk (write it with
    jaxship.simulate(..., save="final") or save=observe for speed: nothing
    stored per step). out_dir: keep per-chunk
    results there and resume from them. on_chunk(index, outputs) runs after
    each chunk is stored (raising in it interrupts the run, keeping what is
    written). max_chunks: compute at most this many new chunks in this call.
    Returns a Result; if chunks are still missing (max_chunks), outputs and
    samples hold only the finished chunks, in order, and Result.n_chunks says
    how many there are in total.
    """
    n = int(n)
    chunk_size = int(min(chunk_size, n))
    mesh = _mesh(devices)
    if chunk_size % mesh.size:
        chunk_size += mesh.size - chunk_size % mesh.size
    n_chunks = -(-n // chunk_size)
    out_struct = jax.eval_shape(lambda i: fn(*sampler.apply(sampler.one(i))), jnp.int32(0))
    leaves_struct, treedef = jax.tree.flatten(out_struct)

    folder = None
    if out_dir is not None:
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        want = _manifest(sampler, n, chunk_size, out_struct, label)
        mpath = folder / "manifest.json"
        if mpath.exists():
            _check_manifest(mpath, want)
        else:
            mpath.write_text(json.dumps(want, indent=1))

    evaluate = None
    chunks, computed = {}, []
    iterator = range(n_chunks)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc="monte-carlo chunks")
    for c in iterator:
        path = None if folder is None else folder / f"chunk_{c:06d}.npz"
        count = min(chunk_size, n - c * chunk_size)
        if path is not None and path.exists():
            chunks[c] = _load_chunk(path, sampler.names, len(leaves_struct))
            continue
        if max_chunks is not None and len(computed) >= max_chunks:
            continue
        if evaluate is None:
            evaluate = batched(fn, sampler, devices)
        idx = jnp.arange(c * chunk_size, (c + 1) * chunk_size)  # the last chunk is padded, then cut
        drawn, out = evaluate(idx)
        drawn = {k: np.asarray(v)[:count] for k, v in drawn.items()}
        leaves = [np.asarray(a)[:count] for a in jax.tree.leaves(out)]
        if path is not None:
            _save_chunk(path, drawn, leaves)
        chunks[c] = (drawn, leaves)
        computed.append(c)
        if on_chunk is not None:
            on_chunk(c, jax.tree.unflatten(treedef, leaves))

    done = sorted(chunks)
    samples = {k: np.concatenate([chunks[c][0][k] for c in done]) if done else np.zeros(0) for k in sampler.names}
    leaves = [np.concatenate([chunks[c][1][i] for c in done]) if done else np.zeros((0,) + s.shape, s.dtype)
              for i, s in enumerate(leaves_struct)]
    return Result(outputs=jax.tree.unflatten(treedef, leaves), samples=samples, computed=computed,
                  n_chunks=n_chunks)


def _save_chunk(path, drawn, leaves):
    tmp = path.with_name(path.stem + ".tmp.npz")
    arrays = {f"sample:{k}": v for k, v in drawn.items()}
    arrays.update({f"out:{i}": a for i, a in enumerate(leaves)})
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


def _load_chunk(path, names, n_leaves):
    with np.load(path) as data:
        drawn = {k: data[f"sample:{k}"] for k in names}
        leaves = [data[f"out:{i}"] for i in range(n_leaves)]
    return drawn, leaves


def final_state_metric(controls, dt=0.1, steps=600, method="rk4", backend="auto"):
    """A ready-made fn for run(): the final State after `steps` steps under
    constant `controls` (a Control of scalars), via jaxship.simulate(save="final")."""
    from jaxship.simulate import simulate

    def fn(ship, x0):
        return simulate(ship, x0, controls, dt=dt, steps=steps, method=method, save="final", check=False,
                        backend=backend)

    return fn


__all__ = ["Gaussian", "Uniform", "Sampler", "DesignSampler", "Result", "batched", "run", "final_state_metric"]
