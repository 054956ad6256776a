//! Proof that the integrators do not allocate while solving: a counting global allocator
//! (its own test binary, so that nothing else runs in it) and one test.

use std::ops::ControlFlow;

use hfmc_sim::integrators::{Adams, Dopri5, Integrator, OdeSystem, Options, RhsError};

use crate::counting_alloc;

use counting_alloc::count as allocations;

/// Harmonic oscillator `y'' = -ω² y`.
struct Oscillator {
    omega2: f64,
}

impl OdeSystem for Oscillator {
    fn dim(&self) -> usize {
        2
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        dydt[0] = y[1];
        dydt[1] = -self.omega2 * y[0];
        Ok(())
    }
}

/// Solve, interrupt, resume: returns (steps, checksum of the outputs, final error).
fn integrate<I: Integrator>(int: &mut I, outputs: &[f64], discs: &[f64]) -> (u64, f64, f64) {
    let mut sys = Oscillator { omega2: 1.0 };
    let mut sum = 0.0;
    let half = outputs.len() / 2;
    let r = int
        .solve(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            &outputs[..half],
            discs,
            |_t, y, s| {
                sum += y[0] + s.last_step;
                ControlFlow::Continue(())
            },
        )
        .unwrap();
    assert!(!r.interrupted);
    // Stop at the first output of the second half, then resume.
    let r = int
        .resume(&mut sys, &outputs[half..], discs, |_t, y, _s| {
            sum += y[0];
            ControlFlow::Break(())
        })
        .unwrap();
    assert!(r.interrupted);
    let r = int
        .resume(&mut sys, &outputs[half + 1..], discs, |_t, y, _s| {
            sum += y[0];
            ControlFlow::Continue(())
        })
        .unwrap();
    let t_end = outputs[outputs.len() - 1];
    let err = (int.y()[0] - t_end.cos()).abs();
    (r.stats.steps, sum, err)
}

#[test]
fn solving_does_not_allocate() {
    // All setup allocations happen here.
    let outputs: Vec<f64> = (1..=20_000).map(|i| i as f64 * 0.05).collect();
    let discs = [250.0, 500.0, 750.0];
    let opts = Options::new(1e-10, 1e-10);
    let mut dp = Dopri5::new(2, opts.clone()).unwrap();
    let mut ab = Adams::new(2, opts).unwrap();

    // Warm-up (nothing should be lazily allocated, but be fair to one-time effects).
    let dp_ref = integrate(&mut dp, &outputs, &discs);
    let ab_ref = integrate(&mut ab, &outputs, &discs);

    let before = allocations();
    let dp_run = integrate(&mut dp, &outputs, &discs);
    let ab_run = integrate(&mut ab, &outputs, &discs);
    let during = allocations() - before;

    println!(
        "Dopri5: {} steps, Adams: {} steps, allocations: {during}",
        dp_run.0, ab_run.0
    );
    assert_eq!(
        during, 0,
        "the integrators allocated {during} times while solving"
    );
    // Repeated solves are identical and accurate, and long enough to mean something.
    assert_eq!(dp_run, dp_ref);
    assert_eq!(ab_run, ab_ref);
    assert!(dp_run.0 > 5_000 && ab_run.0 > 5_000);
    assert!(dp_run.2 < 1e-6 && ab_run.2 < 1e-6, "{dp_run:?} {ab_run:?}");
    // The counter does count.
    let v = vec![1u8; 16];
    assert!(allocations() > before);
    drop(v);
}
