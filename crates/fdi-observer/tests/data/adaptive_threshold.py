"""Reference values of the adaptive-threshold and calibration-quantile tests
(crates/fdi-observer/src/detection.rs, tests `adaptive_*` and `quantile_*`).

Run: python3 crates/fdi-observer/tests/data/adaptive_threshold.py
"""
import numpy as np
from scipy.optimize import brentq

# A residual ramp r(t) = rho t against J(t) = T + k_x c (1 - exp(-t / tau)): the allowance
# of a state norm that steps from 0 to c at t = 0+ through a first-order filter.
T, k_x, c, tau, rho = 0.01, 0.5, 0.1, 1.0, 0.05
root = brentq(lambda t: rho * t - T - k_x * c * (1.0 - np.exp(-t / tau)), 1e-6, 100.0)
print(f"crossing time of the ramp: {root:.12f} s")
# Without the adaptive part: T / rho.
print(f"fixed-threshold crossing: {T / rho:.12f} s")

# numpy's default (linear) quantile of a known sample.
sample = np.array([0.31, 0.07, 0.92, 0.55, 0.18, 0.74, 0.44, 0.66, 0.29, 0.83, 0.12])
for q in (0.0, 0.5, 0.9, 0.95, 1.0):
    print(f"quantile {q}: {np.quantile(sample, q):.15f}")

# The same channel after a calibration factor gamma = 2 (levels and allowance doubled).
root2 = brentq(lambda t: rho * t - 2.0 * (T + k_x * c * (1.0 - np.exp(-t / tau))), 1e-6, 100.0)
print(f"crossing time with gamma = 2: {root2:.12f} s")
