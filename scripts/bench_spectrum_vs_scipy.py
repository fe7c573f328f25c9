#!/usr/bin/env python3
"""Spectrum stage: meshsal's shift-invert block Lanczos against scipy `eigsh` (ARPACK
shift-invert, the oracle's `eigenpairs`), same matrix, same k, one thread, side by side.

    cargo build --release --example bench_spectrum
    python3 scripts/bench_spectrum_vs_scipy.py [--runs 3] [-k 200] [MESH ...]

Default meshes: dinosaur.obj (14k) and armadillo.obj (43k) from ../shared/data/meshes.
Every run of either solver is its own child process (interleaved: meshsal, scipy, meshsal,
...), so its peak RSS (ru_maxrss from wait4) is its own. Both children get
OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS = 1; meshsal runs with one thread
(the comparison), and once more with 2 threads for an extra column (`--no-threads2` skips it;
its results are bit-identical to the one-thread run).
Timed: the eigensolve on an already built (L, M) — meshsal: factorisation + iteration + the
check of every pair; scipy: `eigsh(L, k, M, sigma, which="LM", tol=0)` (ARPACK's own LU
factorisation included). L = cotan Laplacian, M = mixed Voronoi mass (libigl for scipy, meshsal's
own for meshsal; they agree to 1e-12, tests/operators_reference.rs), sigma = -1e-6 tr(L)/tr(M)
for both. Prints a markdown table of medians.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.environ.get("MESHSAL_SHARED", os.path.join(ROOT, "..", "shared"))
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def scipy_child(mesh, k):
    sys.path.insert(0, os.path.join(SHARED, "oracle"))
    import numpy as np
    import scipy.sparse.linalg as spla
    import meshsal_ref as ref

    V, F = ref.load_mesh(mesh)
    t = time.perf_counter()
    L, M = ref.laplacian_and_mass(V, F)
    t_ops = time.perf_counter() - t
    sigma = ref.default_sigma(L, M)
    v0 = np.random.default_rng(0).standard_normal(L.shape[0])
    t = time.perf_counter()
    lam, Phi = spla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", tol=0.0, v0=v0)
    t_eigs = time.perf_counter() - t
    o = np.argsort(lam)
    lam, Phi = lam[o], Phi[:, o]
    R = L @ Phi - (M @ Phi) * lam[None, :]
    res = np.linalg.norm(R, axis=0) / np.maximum(np.linalg.norm(M @ Phi, axis=0), 1e-300)
    print(json.dumps({"n": int(L.shape[0]), "ops": t_ops, "eigs": t_eigs,
                      "max_rel_residual": float(res[1:].max()), "lam200": float(lam[-1])}))


def run_measured(cmd, env):
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         env={**os.environ, **env})
    chunks = []
    while True:
        b = p.stdout.read()
        if not b:
            break
        chunks.append(b)
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}): {err.decode()[-2000:]}")
    return b"".join(chunks).decode(), ru.ru_maxrss / 1024.0


def meshsal_run(exe, mesh, k, threads=1):
    out, rss = run_measured([exe, mesh, "1", str(threads), "4"],
                            {**ONE_THREAD, "BENCH_K": str(k)})
    line = [l for l in out.splitlines() if l.startswith("n ")][-1]
    f = dict(re.findall(r"(\w+) ([-+0-9.e]+)", line))
    return {"n": int(f["n"]), "ops": float(f["ops"]), "eigs": float(f["eigs"]),
            "max_rel_residual": float(line.split(" res ")[1].split()[0]), "rss": rss}


def scipy_run(mesh, k):
    out, rss = run_measured([sys.executable, os.path.abspath(__file__), "--child-scipy", mesh,
                             "-k", str(k)], ONE_THREAD)
    r = json.loads(out.strip().splitlines()[-1])
    r["rss"] = rss
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("-k", type=int, default=200)
    ap.add_argument("--child-scipy")
    ap.add_argument("--no-threads2", dest="threads2", action="store_false",
                    help="skip the extra meshsal column with 2 threads")
    ap.add_argument("--exe", default=os.path.join(ROOT, "target/release/examples/bench_spectrum"))
    a = ap.parse_args()
    if a.child_scipy:
        scipy_child(a.child_scipy, a.k)
        return
    meshes = a.meshes or [os.path.join(SHARED, "data/meshes", m)
                          for m in ("dinosaur.obj", "armadillo.obj")]
    if not os.path.exists(a.exe):
        sys.exit(f"{a.exe} missing: cargo build --release --example bench_spectrum")
    rows = []
    for mesh in meshes:
        ms, ms2, sc = [], [], []
        for r in range(a.runs):
            ms.append(meshsal_run(a.exe, mesh, a.k))
            if a.threads2:
                ms2.append(meshsal_run(a.exe, mesh, a.k, threads=2))
            sc.append(scipy_run(mesh, a.k))
            two = f", meshsal 2 threads {ms2[-1]['eigs']:.2f} s" if ms2 else ""
            print(f"{os.path.basename(mesh)} run {r + 1}: meshsal {ms[-1]['eigs']:.2f} s{two}, "
                  f"scipy {sc[-1]['eigs']:.2f} s", file=sys.stderr)
        med = lambda xs, key: statistics.median(x[key] for x in xs)
        rows.append((os.path.basename(mesh), ms[0]["n"], sc[0]["n"], med(ms, "eigs"),
                     med(sc, "eigs"), med(ms, "rss"), med(sc, "rss"),
                     max(x["max_rel_residual"] for x in ms), max(x["max_rel_residual"] for x in sc),
                     [x["eigs"] for x in ms], [x["eigs"] for x in sc],
                     med(ms2, "eigs") if ms2 else None, [x["eigs"] for x in ms2]))
    load = open("/proc/loadavg").read().split()[:3]
    col2 = " meshsal 2 threads (s) |" if a.threads2 else ""
    print(f"| mesh | n | meshsal (s) | scipy eigsh (s) | speed-up | meshsal peak RSS (MiB) | "
          f"scipy peak RSS (MiB) | max rel. residual meshsal / scipy |{col2}")
    print("|---|---:|---:|---:|---:|---:|---:|---:|" + ("---:|" if a.threads2 else ""))
    for (m, n, n2, te, ts, re_, rs, rm, rsc, all_m, all_s, te2, _) in rows:
        assert n == n2, f"{m}: meshsal n {n}, scipy n {n2}"
        extra = f" {te2:.2f} |" if te2 is not None else ""
        print(f"| {m} | {n} | **{te:.2f}** | {ts:.2f} | **{ts / te:.1f}×** | {re_:.0f} | {rs:.0f} | "
              f"{rm:.1e} / {rsc:.1e} |{extra}")
    print(f"\nk = {a.k}, one thread, medians of {a.runs} interleaved runs "
          f"(meshsal runs: {[[round(x, 2) for x in r[9]] for r in rows]}, scipy: "
          f"{[[round(x, 2) for x in r[10]] for r in rows]}"
          + (f", meshsal 2 threads: {[[round(x, 2) for x in r[12]] for r in rows]}"
             if a.threads2 else "")
          + f"); load average at the end {' '.join(load)}.")


if __name__ == "__main__":
    main()
