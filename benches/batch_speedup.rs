//! The parallel speed-up of `run_batch` (16 paper polishing runs, states recorded) on 2
//! worker threads against 1, measured as a ratio of one run of both: rounds alternate a
//! 1-thread and a 2-thread batch (the order flips every round, so that a drift of the
//! machine's load or clock falls on both sides alike), and the speed-up of a round is its
//! 1-thread time over its 2-thread time. Prints every round and the median with its
//! min–max spread. `criterion`'s `run_batch/*` (benches/batch.rs) times the two sides
//! minutes apart, which on a shared machine can move either side by ±30 %.
//!
//! `cargo bench --bench batch_speedup` (`HFMC_ROUNDS`, default 15); each round also prints
//! `pair <1-thread ns> <2-thread ns>`, which `scripts/bench-vs-pinocchio.sh` collects.

use std::hint::black_box;
use std::time::Instant;

use hfmc_sim::batch::{BatchOptions, run_batch};
use hfmc_sim::scenarios::{PolishSphere, Recording};

fn time_batch(configs: &[PolishSphere], threads: usize) -> f64 {
    let options = BatchOptions {
        threads: Some(threads),
    };
    let start = Instant::now();
    let out = run_batch(black_box(configs), &options, |_, _| {});
    let s = start.elapsed().as_secs_f64();
    assert!(out.iter().all(|r| r.is_ok()), "a paper run failed");
    black_box(out);
    s
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument is not ours
    let rounds: usize = match std::env::var("HFMC_ROUNDS") {
        Ok(s) => s.parse().expect("HFMC_ROUNDS: a positive integer"),
        Err(_) => 15,
    };
    assert!(rounds > 0, "HFMC_ROUNDS: a positive integer");
    let cfg = PolishSphere {
        recording: Recording::States,
        ..Default::default()
    };
    let configs = vec![cfg; 16];
    // warm-up: page in, let the clock settle
    time_batch(&configs, 1);
    time_batch(&configs, 2);
    let mut ratios = Vec::with_capacity(rounds);
    let (mut one, mut two) = (Vec::new(), Vec::new());
    println!("run_batch of 16 paper runs (states), 1 vs 2 threads, {rounds} alternating rounds");
    for r in 0..rounds {
        let (t1, t2) = if r % 2 == 0 {
            let t1 = time_batch(&configs, 1);
            (t1, time_batch(&configs, 2))
        } else {
            let t2 = time_batch(&configs, 2);
            (time_batch(&configs, 1), t2)
        };
        println!(
            "round {r:>2}: 1 thread {:8.2} ms, 2 threads {:8.2} ms, speed-up {:.2}x",
            1e3 * t1,
            1e3 * t2,
            t1 / t2
        );
        // for scripts/bench-vs-pinocchio.sh: the pair in ns
        println!("pair {:.0} {:.0}", 1e9 * t1, 1e9 * t2);
        ratios.push(t1 / t2);
        one.push(t1);
        two.push(t2);
    }
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    println!(
        "median: 1 thread {:.2} ms, 2 threads {:.2} ms, speed-up {:.2}x (rounds {:.2}-{:.2}x)",
        1e3 * median(&mut one),
        1e3 * median(&mut two),
        median(&mut ratios),
        lo,
        hi
    );
}
