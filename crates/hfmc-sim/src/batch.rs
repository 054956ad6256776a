//! Many variants of the polishing run at once: gains, γ, tolerances, integrator and
//! controller, or a perturbed plant (`plant_disc_mass ≠ 2`), each a [`PolishSphere`] of its
//! own, integrated in parallel on a local [rayon] thread pool.
//!
//! ```no_run
//! use hfmc_sim::batch::{BatchOptions, run_batch, sweep};
//! use hfmc_sim::scenarios::{PolishSphere, Recording};
//!
//! let base = PolishSphere { recording: Recording::States, ..PolishSphere::default() };
//! // K_P = 5, 10, 20 with the critically damped K_D = 2√K_P
//! let variants = sweep(&base, [5.0, 10.0, 20.0], |c, kp| {
//!     c.kp = kp;
//!     c.kd = 2.0 * f64::sqrt(kp);
//! });
//! let results = run_batch(&variants, &BatchOptions::default(), |done, total| {
//!     eprintln!("{done}/{total}");
//! });
//! assert_eq!(results.len(), 3);
//! ```
//!
//! Every variant is prepared and integrated on one worker thread, independently of the
//! others: the results are exactly (bit for bit, apart from `stats.wall_s`) those of
//! [`PolishSphere::run`] called on each variant alone, in the order of the input, and a
//! variant that fails gives its own `Err` while the others run on.

use std::ops::ControlFlow;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use crate::error::Error;
use crate::result::SimResult;
use crate::scenarios::PolishSphere;
use crate::simulate::{RunFailure, SimOptions};
use crate::task::Task;

/// The outcome of one run of a batch: its record, or its [`RunFailure`].
pub type RunOutcome = std::result::Result<SimResult, RunFailure>;

/// How a batch runs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BatchOptions {
    /// Worker threads. `None` (or `Some(0)`): one per core
    /// ([`std::thread::available_parallelism`]). Never more than the number of variants.
    pub threads: Option<usize>,
}

impl BatchOptions {
    /// The number of worker threads for `variants` variants (at least 1).
    pub fn thread_count(&self, variants: usize) -> usize {
        let wanted = match self.threads {
            Some(n) if n > 0 => n,
            _ => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        wanted.min(variants).max(1)
    }
}

/// Runs every configuration (prepare and integrate, [`PolishSphere::run`]) in parallel and
/// returns their outcomes in the order of `configs`.
///
/// `progress(done, total)` is called once after each variant has finished (successfully
/// or not), `total = configs.len()` times in all, with `done` = 1, 2, …, `total` in this
/// order: the calls are serialised (never two at once), so the last one is
/// `(total, total)`. It runs on the worker threads; keep it short.
///
/// A variant that fails yields its [`RunFailure`] (the error and the samples recorded
/// before it, when the integrator gave up part way) and does not disturb the others. A
/// variant that panics (a bug) yields [`Error::Integration`] with the panic's message (and
/// an empty record) instead of tearing down the batch. If the thread pool cannot be created the variants run one
/// after another on the calling thread.
pub fn run_batch<P>(
    configs: &[PolishSphere],
    options: &BatchOptions,
    progress: P,
) -> Vec<RunOutcome>
where
    P: Fn(usize, usize) + Sync,
{
    run_batch_until(configs, options, |done, total| {
        progress(done, total);
        ControlFlow::Continue(())
    })
    .into_iter()
    .map(|r| r.expect("no variant is skipped without a ControlFlow::Break"))
    .collect()
}

/// [`run_batch`] with a way to stop early: once `progress` returns
/// [`ControlFlow::Break`], the variants not started yet are skipped (`None`); those already
/// running finish (their outcome is `Some`, and `progress` is still called for them).
/// Without a `Break` every entry is `Some`.
pub fn run_batch_until<P>(
    configs: &[PolishSphere],
    options: &BatchOptions,
    progress: P,
) -> Vec<Option<RunOutcome>>
where
    P: Fn(usize, usize) -> ControlFlow<()> + Sync,
{
    dispatch_until(configs, options, run_isolated, progress)
}

/// One run of a mixed batch ([`run_items_until`]): a paper run or a task with its options.
#[derive(Clone, Debug)]
pub enum BatchItem {
    /// [`PolishSphere::run`].
    Scenario(PolishSphere),
    /// [`crate::simulate()`] of the task with these options.
    Task(Box<(Task, SimOptions)>),
}

/// [`run_batch_until`] over [`BatchItem`]s: paper runs and tasks in one batch (Python's
/// `hfmc.run_batch`), each outcome that of the item run alone.
pub fn run_items_until<P>(
    items: &[BatchItem],
    options: &BatchOptions,
    progress: P,
) -> Vec<Option<RunOutcome>>
where
    P: Fn(usize, usize) -> ControlFlow<()> + Sync,
{
    let one = |item: &BatchItem| match item {
        BatchItem::Scenario(config) => run_isolated(config),
        BatchItem::Task(pair) => run_task_isolated(&pair.0, &pair.1),
    };
    dispatch_until(items, options, one, progress)
}

/// Runs `run` on every item on the pool, calling `progress(done, total)` after each (in
/// order, never two at once); once it breaks, items not started yet are skipped (`None`).
fn dispatch_until<T: Sync, P>(
    items: &[T],
    options: &BatchOptions,
    run: impl Fn(&T) -> RunOutcome + Sync + Send,
    progress: P,
) -> Vec<Option<RunOutcome>>
where
    P: Fn(usize, usize) -> ControlFlow<()> + Sync,
{
    let total = items.len();
    if total == 0 {
        return Vec::new();
    }
    let done = Mutex::new(0usize);
    let stop = AtomicBool::new(false);
    let one = |item: &T| -> Option<RunOutcome> {
        if stop.load(Ordering::Relaxed) {
            return None;
        }
        let outcome = run(item);
        // serialise the calls so that `done` reaches the callback in order
        let mut count = done.lock().unwrap_or_else(|e| e.into_inner());
        *count += 1;
        if progress(*count, total).is_break() {
            stop.store(true, Ordering::Relaxed);
        }
        Some(outcome)
    };
    map_on_pool(items, options.thread_count(total), one)
}

/// `items.map(one)` in input order on a pool of `threads` threads (in the caller's thread
/// when `threads ≤ 1` or the pool cannot be built).
fn map_on_pool<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    one: impl Fn(&T) -> R + Sync + Send,
) -> Vec<R> {
    let pool = if threads > 1 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("hfmc-batch-{i}"))
            .build()
            .ok()
    } else {
        None
    };
    match pool {
        // with_max_len(1): every item can be stolen on its own (runs differ in length)
        Some(pool) => pool.install(|| items.par_iter().with_max_len(1).map(one).collect()),
        None => items.iter().map(one).collect(),
    }
}

/// The message of a caught panic.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}

/// A panic caught in a run, as a failure with an empty record of `model`'s `m` rows.
fn panicked(
    payload: &(dyn std::any::Any + Send),
    model: &hfmc_core::Model,
    m: usize,
) -> RunFailure {
    RunFailure {
        error: Error::Integration {
            reason: format!("the run panicked: {}", panic_message(payload)),
        },
        partial: Box::new(SimResult::new(model.clone(), m)),
    }
}

/// [`PolishSphere::run`], with a panic turned into an error.
fn run_isolated(config: &PolishSphere) -> RunOutcome {
    catch_unwind(AssertUnwindSafe(|| config.run())).unwrap_or_else(|payload| {
        Err(panicked(
            payload.as_ref(),
            &hfmc_core::robots::paper_arm(),
            3,
        ))
    })
}

/// Runs every task with its options ([`crate::simulate()`]) in parallel, as [`run_batch`]
/// does for [`PolishSphere`]s: outcomes in input order, each exactly that of the task run
/// alone (apart from `stats.wall_s`), a failing or panicking task yielding its own
/// [`RunFailure`] (a panic as [`Error::Integration`] with an empty partial record).
pub fn run_task_batch<P>(
    tasks: &[(Task, SimOptions)],
    options: &BatchOptions,
    progress: P,
) -> Vec<RunOutcome>
where
    P: Fn(usize, usize) + Sync,
{
    let run = |(task, opts): &(Task, SimOptions)| run_task_isolated(task, opts);
    dispatch_until(tasks, options, run, |done, total| {
        progress(done, total);
        ControlFlow::Continue(())
    })
    .into_iter()
    .map(|r| r.expect("no task is skipped without a ControlFlow::Break"))
    .collect()
}

/// [`crate::simulate()`], with a panic turned into an error.
fn run_task_isolated(task: &Task, opts: &SimOptions) -> RunOutcome {
    catch_unwind(AssertUnwindSafe(|| crate::simulate::simulate(task, opts))).unwrap_or_else(
        |payload| {
            let m = task.constraint.dim().min(task.model.dof());
            Err(panicked(payload.as_ref(), &task.model, m))
        },
    )
}

/// One variant of `base` per value, `set(&mut variant, value)` applied to a copy of `base`:
/// `sweep(&base, [1e-4, 1e-6, 1e-8], |c, tol| { c.rtol = tol; c.atol = tol; })`.
pub fn sweep<T, I, F>(base: &PolishSphere, values: I, set: F) -> Vec<PolishSphere>
where
    I: IntoIterator<Item = T>,
    F: Fn(&mut PolishSphere, T),
{
    values
        .into_iter()
        .map(|v| {
            let mut c = base.clone();
            set(&mut c, v);
            c
        })
        .collect()
}

/// The full grid of two parameters, `a` outer and `b` inner (row-major: variant
/// `i·b.len() + j` has `a[i]` and `b[j]`).
pub fn grid<A, B, F>(base: &PolishSphere, a: &[A], b: &[B], set: F) -> Vec<PolishSphere>
where
    F: Fn(&mut PolishSphere, &A, &B),
{
    let mut out = Vec::with_capacity(a.len() * b.len());
    for x in a {
        for y in b {
            let mut c = base.clone();
            set(&mut c, x, y);
            out.push(c);
        }
    }
    out
}

/// Variants of `base` with `K_P = kp·I` and the critically damped `K_D = 2√kp·I`, one per
/// value of `kps` (the paper's gains are `kp = 10`).
pub fn gain_sweep(base: &PolishSphere, kps: &[f64]) -> Vec<PolishSphere> {
    sweep(base, kps.iter().copied(), |c, kp| {
        c.kp = kp;
        c.kd = 2.0 * kp.sqrt();
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_count() {
        let o = BatchOptions { threads: Some(8) };
        assert_eq!(o.thread_count(3), 3);
        assert_eq!(o.thread_count(0), 1);
        assert_eq!(BatchOptions { threads: Some(2) }.thread_count(5), 2);
        assert!(BatchOptions::default().thread_count(64) >= 1);
        assert_eq!(
            BatchOptions { threads: Some(0) }.thread_count(64),
            BatchOptions::default().thread_count(64)
        );
    }

    #[test]
    fn grids() {
        let base = PolishSphere::default();
        let g = grid(&base, &[1.0, 2.0], &[3.0, 4.0, 5.0], |c, &kp, &gamma| {
            c.kp = kp;
            c.gamma = gamma;
        });
        let pairs: Vec<(f64, f64)> = g.iter().map(|c| (c.kp, c.gamma)).collect();
        assert_eq!(
            pairs,
            [
                (1.0, 3.0),
                (1.0, 4.0),
                (1.0, 5.0),
                (2.0, 3.0),
                (2.0, 4.0),
                (2.0, 5.0)
            ]
        );
        let s = gain_sweep(&base, &[4.0, 9.0]);
        assert_eq!((s[0].kp, s[0].kd, s[1].kp, s[1].kd), (4.0, 4.0, 9.0, 6.0));
        assert_eq!(s[0].rtol, base.rtol);
    }

    #[test]
    fn empty_batch() {
        let r = run_batch(&[], &BatchOptions::default(), |_, _| panic!("no progress"));
        assert!(r.is_empty());
    }
}
