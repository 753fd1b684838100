//! Benchmark, not a timed test: `cargo test --release --test it uncertainty_bench:: -- --ignored --nocapture`
//! prints the time for a million evaluations of a 6-factor, 28-term
//! full-quadratic polynomial (target: under 1 s on the 2-core machine).

#[test]
#[ignore]
fn million_evaluations() {
    let secs = repose::uncertainty::bench_million();
    println!(
        "1e6 evaluations of a 28-term full quadratic: {secs:.4} s on {} rayon threads",
        rayon::current_num_threads()
    );
}
