//! The Gauss-Jordan inverse of the sign-function iteration, portable (AVX2 + FMA, chunks of
//! four) against the AVX-512 kernel, on fixed well-conditioned matrices of the sizes of a
//! 10-state (20 x 20) and a 16-state (32 x 32) CARE Hamiltonian.
//!
//! `cargo bench -p riccati --bench dense`

use criterion::{criterion_group, criterion_main, Criterion};
use riccati::bench_support::Inverter;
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

criterion_group!(benches, inverse);
criterion_main!(benches);
