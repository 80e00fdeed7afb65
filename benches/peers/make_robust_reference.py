#!/usr/bin/env python3
"""Reference values for the robust-stability margin tests (crates/lft-uncertainty/tests/data).

Independent of the Rust code: numpy / scipy only, other formulations.
- one parameter: k* = min over both signs of the first t > 0 with an eigenvalue of A + t B on
  the imaginary axis, from the generalized eigenvalues (scipy QZ) of the Kronecker sum
  (A (+) A) v = -t (B (+) B) v, each candidate checked by the eigenvalues of A + t B;
- two and three parameters: the same exact ray computation over a dense grid of directions
  on the surface of the box (every face, `grid` points per free coordinate); the minimum
  is an estimate of k* from above, accurate to the grid;
- complex full block: ||F (sI - A)^-1 E||_inf from a dense logarithmic frequency grid of
  sigma_max refined by bounded scalar minimization (no Hamiltonian).

Usage: python3 benches/peers/make_robust_reference.py > crates/lft-uncertainty/tests/data/robust_reference.json
"""
import itertools
import json
import sys

import numpy as np
import scipy.linalg as sl
from scipy.optimize import minimize_scalar


def first_crossing(A, B):
    n = A.shape[0]
    I = np.eye(n)
    KA = np.kron(A, I) + np.kron(I, A)
    KB = np.kron(B, I) + np.kron(I, B)
    w = sl.eig(KA, -KB, right=False)
    cands = sorted(x.real for x in w
                   if np.isfinite(x) and abs(x.imag) <= 1e-4 * abs(x) and x.real > 0)
    for t in cands:
        ev = np.linalg.eigvals(A + t * B)
        scale = np.abs(A).max() + t * np.abs(B).max()
        if np.min(np.abs(ev.real)) <= 1e-6 * scale:
            return t
    return np.inf


def param_mats(E, F, blocks):
    out, c = [], 0
    for r in blocks:
        out.append(E[:, c:c + r] @ F[c:c + r, :])
        c += r
    return out


def kstar(A, Ai, grid):
    q = len(Ai)
    if q == 1:
        return min(first_crossing(A, Ai[0]), first_crossing(A, -Ai[0]))
    g = np.linspace(-1.0, 1.0, grid)
    best = np.inf
    for face in range(q):
        for rest in itertools.product(g, repeat=q - 1):
            d = list(rest)
            d.insert(face, 1.0)
            B = sum(di * a for di, a in zip(d, Ai))
            # both signs of the face direction
            best = min(best, first_crossing(A, B), first_crossing(A, -B))
    return best


def hinf(A, E, F):
    def smax(w):
        G = F @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, E)
        return np.linalg.svd(G, compute_uv=False)[0]
    ws = np.concatenate([[0.0], np.logspace(-4, 4, 20001)])
    vals = [smax(w) for w in ws]
    i = int(np.argmax(vals))
    best, wbest = vals[i], ws[i]
    if 0 < i < len(ws) - 1:
        r = minimize_scalar(lambda w: -smax(w), bounds=(ws[i - 1], ws[i + 1]),
                            method="bounded", options={"xatol": 1e-12})
        if -r.fun > best:
            best, wbest = -r.fun, r.x
    return best, wbest


def stable_random(rng, n, shift):
    A = rng.standard_normal((n, n))
    return A - (np.max(np.linalg.eigvals(A).real) + shift) * np.eye(n)


def main():
    rng = np.random.default_rng(18)
    cases = []
    specs = [("one_a", 4, [1], 121), ("one_b", 5, [1], 121), ("one_rank2", 4, [2], 121),
             ("two_a", 4, [1, 1], 401), ("two_b", 5, [1, 1], 401), ("two_repeated", 4, [2, 1], 401),
             ("three_a", 4, [1, 1, 1], 61), ("three_b", 3, [1, 1, 1], 61)]
    for name, n, blocks, grid in specs:
        A = stable_random(rng, n, 0.5)
        m = sum(blocks)
        E = rng.standard_normal((n, m))
        F = rng.standard_normal((m, n))
        Ai = param_mats(E, F, blocks)
        k = kstar(A, Ai, grid)
        gamma, wpk = hinf(A, E, F)
        cases.append({"name": name, "blocks": blocks, "a": A.tolist(), "e": E.tolist(),
                      "f": F.tolist(), "kstar": k, "exact": len(blocks) == 1,
                      "grid": grid, "hinf": gamma, "hinf_frequency": wpk})
        print(name, k, 1 / gamma, file=sys.stderr)
    json.dump({"generator": "benches/peers/make_robust_reference.py (numpy "
               + np.__version__ + ", scipy " + __import__("scipy").__version__ + ")",
               "cases": cases}, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
