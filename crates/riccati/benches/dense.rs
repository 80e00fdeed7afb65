//! The Gauss-Jordan inverse of the sign-function iteration, portable (AVX2 + FMA, chunks of
//! four) against the AVX-512 kernel, on fixed well-conditioned matrices of the sizes of a
//! 10-state (20 x 20) and a 16-state (32 x 32) CARE Hamiltonian.
//!
//! Also the sign iteration's update `Z <- h1 Z + h2 Z⁻¹` with its 1-norms (two per timed
//! iteration), portable against AVX-512.
//!
//! `cargo bench -p riccati --bench dense`

use criterion::{criterion_group, criterion_main, Criterion};
use riccati::bench_support::{Inverter, Update};
use std::hint::black_box;

/// A fixed matrix with entries uniform in [-0.5, 0.5) (a linear congruential generator).
fn matrix(n: usize) -> Vec<f64> {
    let mut s = 20_261_213u64 + n as u64;
    (0..n * n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
        .collect()
}

fn inverse(c: &mut Criterion) {
    let mut group = c.benchmark_group("inverse");
    for n in [20, 32] {
        let a = matrix(n);
        let mut inverter = Inverter::new(n);
        group.bench_function(format!("portable_{n}"), |bench| {
            bench.iter(|| inverter.invert_portable(black_box(&a)))
        });
        if inverter.invert_avx512(&a).is_some() {
            group.bench_function(format!("avx512_{n}"), |bench| {
                bench.iter(|| inverter.invert_avx512(black_box(&a)))
            });
        }
    }
    group.finish();
}

fn update(c: &mut Criterion) {
    let mut group = c.benchmark_group("sign_update");
    let n = 20;
    let (z, inv) = (matrix(n), matrix(n + 1)[..n * n].to_vec());
    let mut update = Update::new(&z, &inv, n);
    // Two updates per iteration, with scalings that bring z back (it stays bounded).
    group.bench_function("portable_20", |bench| {
        bench.iter(|| (update.portable(0.5, 0.5), update.portable(2.0, -1.0)))
    });
    if update.avx512(1.0, 0.0).is_some() {
        group.bench_function("avx512_20", |bench| {
            bench.iter(|| (update.avx512(0.5, 0.5), update.avx512(2.0, -1.0)))
        });
    }
    group.finish();
}

criterion_group!(benches, inverse, update);
criterion_main!(benches);
