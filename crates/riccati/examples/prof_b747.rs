fn main() {
    let m = ftc_core::LinearModel::from_file("configs/models/b747_appendix_b.toml").unwrap();
    let q = faer::Mat::<f64>::identity(10, 10);
    let r = faer::Mat::<f64>::identity(8, 8);
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(20);
    let t = std::time::Instant::now();
    for _ in 0..n {
        let s = riccati::solve_care(m.a.as_ref(), m.b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        std::hint::black_box(s);
    }
    println!("{:.1} us", t.elapsed().as_secs_f64() / n as f64 * 1e6);
}
