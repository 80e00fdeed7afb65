"""numpy's eigenvalues of the two servo loops on the damaged aircraft (no vertical tail).

Reads tests/data/damaged_servo.json (the damaged aircraft's linearization A, B at its trim,
the damaged design's K and P, the intact design's K, the intact design model's B, the
allocator's units, weights and gamma, the effectors' lags; written by
`cargo test --release -p montecarlo --test integration -- --ignored dump_damaged_servo`),
assembles each loop with the effectors' first-order lags here, states [x; z; u]:

    x' = A x + B E u,   z' = (psi, h, V) of x,   tau u' = S P_n K [x; z] - u,

and adds the largest real part of each loop's eigenvalues (np.linalg.eigvals) to the file:
`lagged_max_real_part` (the damaged design) and `intact_lagged_max_real_part` (the intact
design's K with its allocator told the rudder is lost, P computed here from the intact
model's p, q, r, V rows).

    python3 crates/montecarlo/tests/data/make_damaged_servo_reference.py
"""

import json
import pathlib

import numpy as np

PATH = pathlib.Path(__file__).with_name("damaged_servo.json")
PSI, H, V = 8, 9, 3
VIRTUAL_ROWS = [0, 1, 2, 3]


def lagged_loop(a, b, eff, scale, p, k, lag):
    n, m = b.shape
    nz = 3
    na = n + nz
    pn = p / scale[:, None]
    g = scale[:, None] * (pn @ k)  # the command of each effector per augmented state
    out = np.zeros((na + m, na + m))
    out[:n, :n] = a
    out[:n, na:] = b * eff[None, :]
    for i, s in enumerate([PSI, H, V]):
        out[n + i, s] = 1.0
    tau = np.maximum(lag, 1e-6)
    out[na:, :na] = g / tau[:, None]
    out[na:, na:] = -np.diag(1.0 / tau)
    return out


def allocator_map(bv, scale, eff, w_u, gamma):
    bn = bv * (scale * eff)[None, :]
    h = np.diag(w_u**2) + gamma * bn.T @ bn
    pn = np.linalg.solve(h, gamma * bn.T)
    return scale[:, None] * pn


def main():
    d = json.loads(PATH.read_text())
    a, b = np.array(d["a"]), np.array(d["b"])
    eff, lag = np.array(d["effectiveness"]), np.array(d["lag"])
    scale = np.array(d["scale"])
    damaged = lagged_loop(a, b, eff, scale, np.array(d["p"]), np.array(d["k"]), lag)
    d["lagged_max_real_part"] = float(np.linalg.eigvals(damaged).real.max())
    s_i = np.array(d["scale_intact"])
    bv = np.array(d["b_intact"])[VIRTUAL_ROWS, :]
    p_i = allocator_map(bv, s_i, eff, np.array(d["w_u"]), d["gamma"])
    intact = lagged_loop(a, b, eff, s_i, p_i, np.array(d["k_intact"]), lag)
    d["intact_lagged_max_real_part"] = float(np.linalg.eigvals(intact).real.max())
    PATH.write_text(json.dumps(d, indent=2) + "\n")
    print(d["lagged_max_real_part"], d["intact_lagged_max_real_part"])


if __name__ == "__main__":
    main()
