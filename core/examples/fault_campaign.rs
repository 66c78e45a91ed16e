//! The full fault campaign: `cargo run --release -p ftc-core --example fault_campaign -- 10000 [seed]`.
//! Random multi-joint fault schedules under random actions; prints the
//! report as JSON and exits non-zero on any violation.

use std::sync::Arc;

fn main() {
    let mut args = std::env::args().skip(1);
    let episodes: usize = args
        .next()
        .map_or(10_000, |a| a.parse().expect("episodes: a number"));
    let seed: u64 = args
        .next()
        .map_or(0, |a| a.parse().expect("seed: a number"));
    let cfg = Arc::new(ftc_core::config::TaskConfig::shipped().expect("shipped task"));
    let started = std::time::Instant::now();
    let r = ftc_core::campaign::run_campaign(&cfg, episodes, seed).expect("campaign");
    println!("{}", serde_json::to_string_pretty(&r).expect("json"));
    println!(
        "{} episodes, {} control steps in {:.1} s",
        r.episodes,
        r.steps,
        started.elapsed().as_secs_f64()
    );
    if !r.passed() {
        std::process::exit(1);
    }
}
