"""Mutation fuzz of every file reader: ship files, trial logs with their JSON
sidecars, MARIN KVLCC2 .dat files and jaxship's CSV dialect (jaxship.csvio). A reader must either read a mutated
file or raise one of the project's own errors (jaxship.errors.JaxshipError);
anything else (KeyError, TypeError, UnicodeDecodeError, IndexError, ...) is a
finding.

tests/test_fuzz.py runs a bounded, seeded fuzz in CI. The big fuzz runs
outside CI:

    python -m tests.fuzz_readers --ships 10000 --logs 10000 --dats 2000 --csvs 2000 --seed 1

and prints the counts (read, rejected with a project error, findings) and
every finding with the mutation that produced it.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import re
import sys
import tempfile
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHIP_DIR = ROOT / "jaxship" / "ships"
LOG_DIR = ROOT / "datasets" / "sr108"

NUMBER = re.compile(r"(?<![\w.])[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(?![\w.])")
TOKENS = ["-1", "0", "0.0", "-0.0", "1e400", "-1e400", "1e-320", "nan", "inf", "-inf", '"x"', "true", "[1, 2]",
          "{}", "", "99999999999999999999999999", "1e308", "0x10", "1_000", "'", '"', "[", "]", "=", "\\u0000",
          "é", "\t", "#", "null", "[]", "{\"a\": 1}", "1,2", ",", ";", "1.5e9", "-35"]
JSON_VALUES = [None, [], {}, "s", 1, -1, 0, 1.5, -0.0, True, False, [1, "a"], {"u": "x"}, {"u": None}, 1e308,
               "nan", [None], {"a": {"b": []}}]


# --- mutations -----------------------------------------------------------------------------------

def _replace_number(rng, text):
    spots = list(NUMBER.finditer(text))
    if not spots:
        return text, "no number"
    m = rng.choice(spots)
    tok = rng.choice(TOKENS)
    return text[:m.start()] + tok + text[m.end():], f"number {m.group(0)!r} at {m.start()} -> {tok!r}"


def _lines(rng, text):
    lines = text.split("\n")
    if len(lines) < 2:
        return text, "one line"
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    op = rng.choice(("delete", "duplicate", "swap", "blank", "truncate-line"))
    if op == "delete":
        del lines[i]
    elif op == "duplicate":
        lines.insert(j, lines[i])
    elif op == "swap":
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "blank":
        lines[i] = ""
    else:
        lines[i] = lines[i][: rng.randrange(len(lines[i]) + 1)]
    return "\n".join(lines), f"line {op} {i}/{j}"


def _chars(rng, text):
    if not text:
        return text, "empty"
    i = rng.randrange(len(text))
    op = rng.choice(("delete", "insert", "replace", "truncate"))
    ch = rng.choice(['"', "'", "[", "]", "=", ",", "\n", "\x00", "\\", "{", "}", "é", " ", "-", ".", "e", "#"])
    if op == "delete":
        return text[:i] + text[i + 1:], f"delete char {i}"
    if op == "insert":
        return text[:i] + ch + text[i:], f"insert {ch!r} at {i}"
    if op == "replace":
        return text[:i] + ch + text[i + 1:], f"replace char {i} with {ch!r}"
    return text[:i], f"truncate at {i}"


MUTATORS = (_replace_number, _replace_number, _replace_number, _lines, _lines, _chars)


def mutate_text(rng, text, rounds=None):
    """text with 1-4 random mutations; -> (text, description)."""
    done = []
    for _ in range(rounds or rng.randint(1, 4)):
        text, what = rng.choice(MUTATORS)(rng, text)
        done.append(what)
    return text, "; ".join(done)


def to_bytes(rng, text):
    """Encode, sometimes as latin-1 or with a stray non-UTF-8 byte."""
    r = rng.random()
    if r < 0.05:
        return text.encode("latin-1", errors="replace"), " [latin-1]"
    if r < 0.10:
        data = bytearray(text.encode("utf-8"))
        if data:
            data[rng.randrange(len(data))] = rng.choice((0xFF, 0xC3, 0x80, 0x00))
        return bytes(data), " [bad byte]"
    return text.encode("utf-8"), ""


def _fresh(value):
    return json.loads(json.dumps(value))


def mutate_json(rng, meta):
    """A structurally mutated sidecar (a JSON value) and a description."""
    r = rng.random()
    if r < 0.1:
        v = _fresh(rng.choice(JSON_VALUES))
        return v, f"sidecar replaced by {json.dumps(v)}"
    meta = json.loads(json.dumps(meta))
    what = []
    for _ in range(rng.randint(1, 3)):
        target, path = meta, "sidecar"
        while isinstance(target, dict) and target and rng.random() < 0.6:
            key = rng.choice(list(target))
            if isinstance(target[key], dict) and target[key]:
                target, path = target[key], f"{path}.{key}"
            else:
                break
        if not isinstance(target, dict) or not target:
            continue
        key = rng.choice(list(target))
        if rng.random() < 0.25:
            del target[key]
            what.append(f"delete {path}.{key}")
        else:
            v = _fresh(rng.choice(JSON_VALUES))   # a copy: never share (or cycle) the constants
            target[key] = v
            what.append(f"{path}.{key} = {json.dumps(v)}")
    return meta, "; ".join(what) or "unchanged"


# --- the readers ---------------------------------------------------------------------------------

def _allowed():
    from jaxship.errors import JaxshipError

    return JaxshipError


def try_read(reader, path, what, findings, counts):
    allowed = _allowed()
    try:
        reader(path)
        counts["read"] += 1
    except allowed:
        counts["rejected"] += 1
    except Exception as exc:   # a finding: not a project error
        counts["findings"] += 1
        findings.append({"mutation": what, "type": type(exc).__name__, "error": str(exc)[:300],
                         "where": traceback.format_exc().strip().splitlines()[-3][:200]})


def ship_bases():
    return {p.name: p.read_text() for p in sorted(SHIP_DIR.glob("*.toml"))}


def fuzz_ships(n, seed, folder, findings):
    import jaxship

    rng = random.Random(seed)
    bases = ship_bases()
    counts = {"read": 0, "rejected": 0, "findings": 0}
    folder = Path(folder)
    for k in range(n):
        name = rng.choice(sorted(bases))
        text, what = mutate_text(rng, bases[name])
        data, how = to_bytes(rng, text)
        path = folder / f"ship_{k % 50}.toml"
        path.write_bytes(data)
        try_read(jaxship.load_ship, path, f"ship {k} ({name}): {what}{how}", findings, counts)
    return counts


def short_log(name="zigzag_10_10", rows=60):
    """(csv text, sidecar dict) of a shipped log cut to its first rows."""
    lines = (LOG_DIR / f"{name}.csv").read_text().splitlines()
    return "\n".join(lines[: rows + 1]) + "\n", json.loads((LOG_DIR / f"{name}.json").read_text())


def fuzz_logs(n, seed, folder, findings):
    from identification.trials import read_trial

    rng = random.Random(seed)
    bases = [short_log(p.stem) for p in sorted(LOG_DIR.glob("*.csv"))]
    counts = {"read": 0, "rejected": 0, "findings": 0}
    folder = Path(folder)
    for k in range(n):
        csv_text, meta = rng.choice(bases)
        what = []
        if rng.random() < 0.6:
            csv_text, w = mutate_text(rng, csv_text)
            what.append("csv: " + w)
        data, how = to_bytes(rng, csv_text)
        path = folder / f"log_{k % 50}.csv"
        path.write_bytes(data)
        side = path.with_suffix(".json")
        r = rng.random()
        if r < 0.45:
            meta, w = mutate_json(rng, meta)
            side.write_text(json.dumps(meta))
            what.append(w)
        elif r < 0.6:
            text, w = mutate_text(rng, json.dumps(meta, indent=1))
            side.write_bytes(to_bytes(rng, text)[0])
            what.append("sidecar text: " + w)
        elif r < 0.65:
            side.unlink(missing_ok=True)
            what.append("no sidecar")
        else:
            side.write_text(json.dumps(meta))
        try_read(read_trial, path, f"log {k}: {'; '.join(what) or 'unchanged'}{how}", findings, counts)
    return counts


def synthetic_dat(rows=80):
    """A MARIN KVLCC2 .dat in the published layout (two title lines, a blank, rows of 11 numbers in %.2E):
    a made-up 10/10 zigzag, not the data."""
    out = ["MARIN(Maritime Research Institute Netherlands)", "Zig-zag manoeuvring for KVLCC2 : 10 / 10", ""]
    for i in range(rows):
        t = 0.135 * i
        psi = 10 * math.sin(0.05 * t)
        delta = 10.0 if math.cos(0.05 * t) > 0 else -10.0
        r = 0.5 * math.cos(0.05 * t)   # deg/s, the rate of psi (deg)
        # t, x, y, phi, psi, u_earth, v_earth, p, r, delta, n (the file's column order)
        vals = [t, 1.09 * t, 0.01 * t, 0.09, psi, 1.09, 0.01, -0.0025, r, delta, 91.6]
        out.append("\t".join(f"{v:.2E}" for v in vals))
    return "\n".join(out) + "\n"


def fuzz_dats(n, seed, folder, findings):
    from identification.trials import read_kvlcc2_dat

    rng = random.Random(seed)
    base = synthetic_dat()
    counts = {"read": 0, "rejected": 0, "findings": 0}
    folder = Path(folder)
    for k in range(n):
        r = rng.random()
        if r < 0.05:
            text, what = "", "empty"
        elif r < 0.1:
            text, what = "\n".join(base.splitlines()[:3 + rng.randint(0, 2)]), "title and at most two rows"
        else:
            text, what = mutate_text(rng, base)
        data, how = to_bytes(rng, text)
        if rng.random() < 0.03:
            data, how = bytes(rng.randrange(256) for _ in range(rng.randint(1, 400))), " [random bytes]"
        path = folder / f"run_{k % 50}.dat"
        path.write_bytes(data)
        try_read(read_kvlcc2_dat, path, f"dat {k}: {what}{how}", findings, counts)
    return counts


def fuzz_csvs(n, seed, folder, findings):
    """jaxship.csvio.read_columns, the dialect of every CSV the command line writes."""
    from jaxship import csvio

    rng = random.Random(seed)
    base = short_log("turning_35_stbd", rows=30)[0]
    counts = {"read": 0, "rejected": 0, "findings": 0}
    folder = Path(folder)
    for k in range(n):
        text, what = mutate_text(rng, base)
        data, how = to_bytes(rng, text)
        path = folder / f"cols_{k % 50}.csv"
        path.write_bytes(data)
        try_read(csvio.read_columns, path, f"csv {k}: {what}{how}", findings, counts)
    return counts


def run(ships=0, logs=0, dats=0, seed=0, csvs=0):
    """{reader: counts} and the findings."""
    findings = []
    with tempfile.TemporaryDirectory(prefix="jaxship-fuzz-") as folder:
        out = {}
        if ships:
            out["ships"] = fuzz_ships(ships, seed, folder, findings)
        if logs:
            out["logs"] = fuzz_logs(logs, seed + 1, folder, findings)
        if dats:
            out["dats"] = fuzz_dats(dats, seed + 2, folder, findings)
        if csvs:
            out["csvs"] = fuzz_csvs(csvs, seed + 3, folder, findings)
    return out, findings


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ships", type=int, default=10000)
    ap.add_argument("--logs", type=int, default=10000)
    ap.add_argument("--dats", type=int, default=2000)
    ap.add_argument("--csvs", type=int, default=2000, help="CSVs in jaxship's dialect (jaxship.csvio)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--show", type=int, default=20, help="findings to print in full")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    counts, findings = run(args.ships, args.logs, args.dats, args.seed, args.csvs)
    for reader, c in counts.items():
        print(f"{reader:6s} {sum(c.values()):6d} files: {c['read']} read, {c['rejected']} rejected with a "
              f"project error, {c['findings']} findings")
    kinds = {}
    for f in findings:
        kinds.setdefault((f["type"], f["where"]), []).append(f)
    for (typ, where), fs in sorted(kinds.items(), key=lambda kv: -len(kv[1])):
        print(f"  {len(fs):5d} x {typ} at {where}\n        e.g. {fs[0]['mutation']}: {fs[0]['error']}")
    print(f"{time.perf_counter() - t0:.1f} s")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
