#!/usr/bin/env python3
"""The share of (source, target) vertex pairs that lie within the largest level t_10 = Dmax/4:
the distances any exact prune must compute (the floor of the stream's Dist stage).

    meshsal spectrum MESH -o DIR      # writes DIR/eigenvalues.csv, DIR/eigenvectors.npy
    python3 scripts/pair_share.py DIR [DMAX]

DMAX (optional): the exact Dmax, e.g. `dmax` of `meshsal saliency`'s timings.json; with it the
pairs are counted in one pass and no n×n array is kept (needed at 43k: 7.5 GB otherwise).

Embedding w_i = (φ_k(i)/λ_k)_{k≥2} (Eq. 2), D² = ‖w_s‖² + ‖w_j‖² − 2 w_s·w_j clamped at 0,
all n² pairs in blocks of 2000 sources (O(n²·m) flops: seconds at 14k, minutes at 43k).
"""
import sys

import numpy as np


def main():
    d = sys.argv[1]
    phi = np.load(d + "/eigenvectors.npy")
    lam = np.loadtxt(d + "/eigenvalues.csv")
    w = phi[:, 1:] / lam[1:]
    n = w.shape[0]
    sq = (w * w).sum(1)
    given = float(sys.argv[2]) if len(sys.argv) > 2 else None
    blocks = []
    dmax2 = 0.0
    inside = 0
    for s in range(0, n, 2000):
        d2 = sq[s : s + 2000, None] + sq[None, :] - 2.0 * (w[s : s + 2000] @ w.T)
        np.maximum(d2, 0.0, out=d2)
        dmax2 = max(dmax2, float(d2.max()))
        if given is None:
            blocks.append(d2.astype(np.float32))
        else:
            inside += int((d2 < (given / 4.0) ** 2).sum())
    if given is not None and abs(np.sqrt(dmax2) - given) > 1e-9 * given:
        sys.exit(f"pair_share: DMAX {given} differs from the pairs' maximum {np.sqrt(dmax2)}")
    t10 = np.sqrt(dmax2) / 4.0
    inside += sum(int((b < t10 * t10).sum()) for b in blocks)
    print(f"n {n}  Dmax {np.sqrt(dmax2):.6g}  pairs with D < Dmax/4: {inside / n / n:.4f}")


if __name__ == "__main__":
    main()
