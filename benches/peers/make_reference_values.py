#!/usr/bin/env python3
"""Reference values for the Rust CARE / LQR / reconfigurable-LQR solver.

Solves a set of continuous algebraic Riccati equations

    A'X + XA - X G X + Q = 0,   G = B R^{-1} B'

with scipy.linalg.solve_continuous_are and, as an independent second tool,
python-control's care() on the SLICOT backend (slycot), and writes

    crates/riccati/tests/data/care_reference.json

with X, the LQR gain K = -R^{-1} B' X (thesis sign convention u = K x), the
closed-loop poles eig(A + B K) and the relative residual

    ||A'X + XA - XGX + Q||_F / (||A'X||_F + ||XA||_F + ||XGX||_F + ||Q||_F).

Fault cases follow thesis Theorems 2/3: B_min = B (I - sum_i e_i e_i' eps_i),
X, K and the poles are those of the worst-case CARE with (A, B_min, Q, R).

It also writes the CARE input files read by the Rust benchmark and by
`ftc care FILE.toml`:

    configs/problems/care_b747_nominal.toml   (Appendix B A0, B0, Q = I, R = I)
    configs/problems/care_n50.toml            (random n = 50, m = 10 problem)

Rerun from the repository root (needs numpy, scipy, control, slycot):

    python3 benches/peers/make_reference_values.py
"""

import json
import tomllib
from pathlib import Path

import control
import numpy as np
import scipy
import scipy.linalg as sla
import slycot

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "configs/models/b747_appendix_b.toml"
OUT_JSON = ROOT / "crates/riccati/tests/data/care_reference.json"
PROBLEMS = ROOT / "configs/problems"
GENERATOR = "benches/peers/make_reference_values.py"


def relative_residual(A, B, Q, R, X):
    G = B @ np.linalg.solve(R, B.T)
    AtX, XA, XGX = A.T @ X, X @ A, X @ G @ X
    fro = np.linalg.norm
    return fro(AtX + XA - XGX + Q) / (fro(AtX) + fro(XA) + fro(XGX) + fro(Q))


def newton_step(A, B, Q, R, X):
    """One Newton-Kleinman step: solve (A - G X)' dX + dX (A - G X) = -Res(X)."""
    G = B @ np.linalg.solve(R, B.T)
    Ac = A - G @ X
    res = A.T @ X + X @ A - X @ G @ X + Q
    dX = sla.solve_continuous_lyapunov(Ac.T, -res)
    return X + 0.5 * (dX + dX.T)


def b_min(B, faults):
    """B (I - sum_i e_i e_i' eps_i): column i scaled by 1 - eps_i."""
    scale = np.ones(B.shape[1])
    for f in faults:
        scale[f["input"]] -= f["eps_max"]
    return B * scale


def solve_case(name, description, A, B, Q, R, faults=()):
    faults = list(faults)
    Bm = b_min(B, faults)
    X_sp = sla.solve_continuous_are(A, Bm, Q, R)
    X_sp = 0.5 * (X_sp + X_sp.T)
    X_ct, _, _ = control.care(A, Bm, Q, R, method="slycot")
    res_sp = relative_residual(A, Bm, Q, R, X_sp)
    res_ct = relative_residual(A, Bm, Q, R, X_ct)
    diff = np.max(np.abs(X_sp - X_ct)) / np.max(np.abs(X_sp))

    X, solver = X_sp, "scipy"
    if res_ct >= 1e-10:
        description += (f" Note: python-control (slycot) is inaccurate here (relative residual"
                        f" {res_ct:.2e}), hence the large max_rel_diff_python_control.")
    if res_sp >= 1e-10 and res_ct < res_sp:  # scipy's answer is poor: keep the better one
        X, solver = 0.5 * (X_ct + X_ct.T), "python-control (slycot)"
        description += (f" X from python-control (slycot): relative residual {res_ct:.2e},"
                        f" scipy {res_sp:.2e}.")
    res = relative_residual(A, Bm, Q, R, X)
    if res >= 1e-10:  # both tools poor: polish the better answer with Newton steps
        for steps in range(1, 4):
            X = newton_step(A, Bm, Q, R, X)
            if relative_residual(A, Bm, Q, R, X) < 1e-14:
                break
        res_new = relative_residual(A, Bm, Q, R, X)
        description += (f" X = {solver} answer (relative residual {res:.2e}) refined by {steps}"
                        f" Newton-Kleinman step(s) to relative residual {res_new:.2e}.")
        solver += f" + {steps} Newton"
        res = res_new

    K = -np.linalg.solve(R, Bm.T @ X)
    poles = sorted(np.linalg.eigvals(A + Bm @ K), key=lambda z: (z.real, z.imag))
    assert max(z.real for z in poles) < 0, f"{name}: closed loop not stable"
    assert res < 1e-10, f"{name}: relative residual {res:.3e} >= 1e-10"
    assert np.all(np.linalg.eigvalsh(X) > -1e-12 * np.max(np.abs(X))), f"{name}: X not PSD"

    case = {
        "name": name,
        "description": description,
        "A": A.tolist(), "B": B.tolist(), "Q": Q.tolist(), "R": R.tolist(),
        "faults": faults,
        "X": X.tolist(), "K": K.tolist(),
        "closed_loop_poles": [[float(z.real), float(z.imag)] for z in poles],
        "relative_residual_scipy": float(res_sp),
        "max_rel_diff_python_control": float(diff),
    }
    summary = (name, A.shape[0], Bm.shape[1], res_sp, res_ct, diff,
               max(z.real for z in poles), solver)
    return case, summary


def oscillators(zeta, freqs):
    blocks = [np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]]) for w in freqs]
    return sla.block_diag(*blocks)


def write_problem(path, header, A, B, Q, R):
    def mat(name, M):
        rows = ",\n".join("  [" + ", ".join(repr(float(v)) for v in row) + "]" for row in M)
        return f"{name} = [\n{rows},\n]\n"

    text = "".join(f"# {line}\n".replace("# \n", "#\n") for line in header.splitlines())
    text += f"# Generated by {GENERATOR}; do not edit by hand.\n\n"
    text += "\n".join(mat(n, M) for n, M in (("A", A), ("B", B), ("Q", Q), ("R", R)))
    path.write_text(text)
    back = tomllib.loads(text)  # round trip must be exact
    for n, M in (("A", A), ("B", B), ("Q", Q), ("R", R)):
        assert np.array_equal(np.array(back[n]), M), f"{path}: {n} does not round-trip"


def main():
    model = tomllib.loads(MODEL.read_text())
    A0 = np.array(model["nominal"]["A"], dtype=float)
    B0 = np.array(model["nominal"]["B"], dtype=float)
    inputs = [u["name"] for u in model["inputs"]]
    assert inputs[1:3] == ["aileron", "rudder"], inputs
    I10, I8 = np.eye(10), np.eye(8)

    # e. lightly damped oscillators, tiny Q
    A_e = oscillators(1e-3, [0.5, 2.0, 7.0])
    B_e = np.random.default_rng(1).standard_normal((6, 2))
    # f. badly scaled: A = D A1 D^-1, B = D B1
    rng = np.random.default_rng(2)
    D = np.diag(np.logspace(-3, 3, 8))
    A1, B1 = rng.standard_normal((8, 8)), rng.standard_normal((8, 3))
    A_f, B_f = D @ A1 @ np.linalg.inv(D), D @ B1
    mags = np.abs(A_f[A_f != 0])
    assert mags.max() / mags.min() >= 1e6
    # g. random n = 50
    rng = np.random.default_rng(3)
    A_g = rng.standard_normal((50, 50)) / np.sqrt(50)
    B_g = rng.standard_normal((50, 10))

    specs = [
        ("b747_nominal", "B747 Appendix B nominal A0, B0; Q = I10, R = I8.",
         A0, B0, I10, I8, []),
        ("b747_rudder80", "Theorem 2: rudder (input 2) worst loss eps_max = 0.8; "
         "worst-case CARE with B_min = B0 (I - 0.8 e2 e2'); Q = I, R = I.",
         A0, B0, I10, I8, [{"input": 2, "eps_max": 0.8}]),
        ("b747_aileron_rudder", "Theorem 3: aileron (input 1) eps_max = 0.5 and rudder "
         "(input 2) eps_max = 0.8; worst-case CARE with B_min; Q = I, R = I.",
         A0, B0, I10, I8, [{"input": 1, "eps_max": 0.5}, {"input": 2, "eps_max": 0.8}]),
        ("b747_weighted", "B747 nominal, Q = diag(1,1,1,0.01,10,10,1,1,0.1,1e-4), "
         "R = diag(1,2,1,3,1e3,1e3,1e3,1e3).",
         A0, B0, np.diag([1, 1, 1, 0.01, 10, 10, 1, 1, 0.1, 1e-4]),
         np.diag([1, 2, 1, 3, 1e3, 1e3, 1e3, 1e3]), []),
        ("light_damping_tiny_q", "n = 6: three oscillators [[0,1],[-w^2,-2 zeta w]], "
         "zeta = 1e-3, w = 0.5, 2, 7 rad/s (block diagonal); B = default_rng(1) "
         "standard normal 6x2; Q = 1e-8 I, R = I.",
         A_e, B_e, 1e-8 * np.eye(6), np.eye(2), []),
        ("badly_scaled", "n = 8: A = D A1 D^-1, B = D B1, D = diag(logspace(-3,3,8)), "
         "A1 (8x8) then B1 (8x3) standard normal from default_rng(2); Q = I, R = I.",
         A_f, B_f, np.eye(8), np.eye(3), []),
        ("random_n50", "n = 50, m = 10: A = default_rng(3) standard normal 50x50 / sqrt(50), "
         "then B standard normal 50x10 from the same generator; Q = I, R = I.",
         A_g, B_g, np.eye(50), np.eye(10), []),
    ]

    cases, rows = [], []
    for spec in specs:
        case, row = solve_case(*spec)
        cases.append(case)
        rows.append(row)

    OUT_JSON.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "generator": GENERATOR,
        "tools": {"numpy": np.__version__, "scipy": scipy.__version__,
                  "control": control.__version__, "slycot": slycot.__version__},
        "cases": cases,
    }
    OUT_JSON.write_text(json.dumps(doc, indent=1) + "\n")

    PROBLEMS.mkdir(parents=True, exist_ok=True)
    write_problem(PROBLEMS / "care_b747_nominal.toml",
                  "CARE input: B747 Appendix B nominal model (A0, B0 copied from\n"
                  "configs/models/b747_appendix_b.toml), Q = I10, R = I8.",
                  A0, B0, I10, I8)
    write_problem(PROBLEMS / "care_n50.toml",
                  "CARE input: random n = 50, m = 10 problem (case random_n50 of\n"
                  "crates/riccati/tests/data/care_reference.json): rng = numpy default_rng(3),\n"
                  "A = rng.standard_normal((50, 50)) / sqrt(50), B = rng.standard_normal((50, 10)),\n"
                  "Q = I50, R = I10.",
                  A_g, B_g, np.eye(50), np.eye(10))

    print(f"{'case':22} {'n':>3} {'m':>3} {'res scipy':>10} {'res slycot':>10} "
          f"{'|dX|/|X|':>10} {'max Re(pole)':>13}  X from")
    for name, n, m, rs, rc, d, re, solver in rows:
        print(f"{name:22} {n:3d} {m:3d} {rs:10.2e} {rc:10.2e} {d:10.2e} {re:13.4e}  {solver}")
    print(f"wrote {OUT_JSON.relative_to(ROOT)} and configs/problems/care_{{b747_nominal,n50}}.toml")


if __name__ == "__main__":
    main()
