//! The full recording of an ideal run on several threads, pipelined with the integration
//! ([`crate::simulate::SimOptions::record_threads`]).
//!
//! The integrating thread publishes its output samples in chunks of [`CHUNK`] to a
//! [`Feed`]; recording threads, each with its own copy of the closed loop, claim the chunks
//! in increasing order ([`Claims`]) as soon as they are published, and the integrating
//! thread joins them when the integration ends. Every sample's record is a function of
//! `(t, z)` alone, so the chunks, each written in place at its rows of the result
//! ([`RowSink`]) and taken in time order ([`assemble`]), are bit for bit the serial record;
//! a failing sample stops the claims, and the record ends as a serial one would: every
//! sample before it, and its states.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};

use hfmc_core::Model;

use crate::error::{Error, Result};
use crate::paths::{Path, TaskConstraint};
use crate::result::{RowSink, SimResult};
use crate::simulate::{TaskClosedLoop, record_sample};
use crate::simulation::SolverSample;

/// Output samples a claim covers.
pub(crate) const CHUNK: usize = 64;

/// The samples published so far: times and states `z` (row after row).
#[derive(Default)]
struct Published {
    times: Vec<f64>,
    states: Vec<f64>,
    /// No more samples will come.
    done: bool,
}

/// The output samples the integrating thread has published, for the recording threads.
pub(crate) struct Feed {
    width: usize,
    published: Mutex<Published>,
    more: Condvar,
}

impl Feed {
    /// A feed of states of `width` (2n) for `samples` samples at most.
    pub(crate) fn new(width: usize, samples: usize) -> Self {
        Self {
            width,
            published: Mutex::new(Published {
                times: Vec::with_capacity(samples),
                states: Vec::with_capacity(samples * width),
                done: false,
            }),
            more: Condvar::new(),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Published> {
        self.published
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Publishes the samples of the states recorded in `r` (`t`, `q`, `q̇`) not yet
    /// published; `done`: the last of them.
    pub(crate) fn publish(&self, r: &SimResult, done: bool) {
        let mut p = self.lock();
        let from = p.times.len();
        p.times.extend_from_slice(&r.t[from..]);
        for i in from..r.t.len() {
            p.states.extend_from_slice(r.q.row(i));
            p.states.extend_from_slice(r.qd.row(i));
        }
        p.done |= done;
        drop(p);
        self.more.notify_all();
    }

    /// Copies the samples `lo..lo + CHUNK` (fewer at the end) into `times`, `states` once
    /// they are published; `false` when there is none (the feed is done before `lo`).
    fn take(&self, lo: usize, times: &mut Vec<f64>, states: &mut Vec<f64>) -> bool {
        let guard = self.lock();
        let p = self
            .more
            .wait_while(guard, |p| !p.done && p.times.len() < lo + CHUNK)
            .unwrap_or_else(PoisonError::into_inner);
        let hi = p.times.len().min(lo + CHUNK);
        if lo >= hi {
            return false;
        }
        times.clear();
        times.extend_from_slice(&p.times[lo..hi]);
        states.clear();
        states.extend_from_slice(&p.states[lo * self.width..hi * self.width]);
        true
    }
}

/// The next chunk to claim, and whether a sample failed (no more claims).
#[derive(Default)]
pub(crate) struct Claims {
    next: AtomicUsize,
    stop: AtomicBool,
}

/// A recorded chunk: its index, and the number of its rows written to the [`RowSink`], or
/// the error of its failing sample and the chunk's record up to it (not written).
pub(crate) struct Block {
    chunk: usize,
    written: std::result::Result<usize, (Error, SimResult)>,
}

/// What every recording thread shares.
pub(crate) struct Shared<'a> {
    pub feed: &'a Feed,
    pub claims: &'a Claims,
    pub path: &'a dyn Path,
    pub constraint: &'a TaskConstraint,
    pub model: &'a Model,
    pub m: usize,
    /// Where the chunks' rows go.
    pub sink: &'a RowSink,
}

/// Claims chunks and records them with `cl` until none is left or a sample failed.
pub(crate) fn record_claimed(cl: &mut TaskClosedLoop, s: &Shared<'_>) -> Vec<Block> {
    let width = s.feed.width;
    let (mut times, mut states) = (Vec::with_capacity(CHUNK), Vec::with_capacity(CHUNK * width));
    let mut blocks = Vec::new();
    // one chunk's record at a time, written to the sink and emptied for the next
    let mut part = SimResult::new(s.model.clone(), s.m);
    part.reserve(CHUNK, true);
    while !s.claims.stop.load(Ordering::Acquire) {
        let chunk = s.claims.next.fetch_add(1, Ordering::AcqRel);
        if !s.feed.take(chunk * CHUNK, &mut times, &mut states) {
            break;
        }
        let outcome = times
            .iter()
            .zip(states.chunks_exact(width))
            .try_for_each(|(&t, z)| record_sample(cl, s.path, s.constraint, &mut part, t, z));
        match outcome {
            Ok(()) => {
                let rows = times.len();
                // SAFETY: the chunk's rows are this thread's alone (claimed once, from
                // `Claims::next`), and the result's full columns are untouched until the
                // threads are joined
                unsafe { s.sink.write(chunk * CHUNK, &mut part, rows) };
                part.clear_full();
                blocks.push(Block {
                    chunk,
                    written: Ok(rows),
                });
            }
            Err(e) => {
                s.claims.stop.store(true, Ordering::Release);
                blocks.push(Block {
                    chunk,
                    written: Err((e, part)),
                });
                break;
            }
        }
    }
    blocks
}

/// Appends the states of one output sample (`t`, `z = (q, q̇)`, the solver's figures)
/// to `r`.
pub(crate) fn push_state(r: &mut SimResult, t: f64, z: &[f64], solver: SolverSample) {
    let n = r.dof();
    r.t.push(t);
    r.q.push(&z[..n]);
    r.qd.push(&z[n..]);
    r.solver.push(solver);
}

/// Keeps the states of the first `rows` output samples of `r` (fewer if it has fewer).
pub(crate) fn keep_states(r: &mut SimResult, rows: usize) {
    let rows = rows.min(r.t.len());
    r.t.truncate(rows);
    r.q.data.truncate(rows * r.q.width);
    r.qd.data.truncate(rows * r.qd.width);
    r.solver.truncate(rows);
}

/// Ends the record `r` (the sink's result) with the blocks in time order, and the states
/// of their samples: the record of every sample up to the first failure (whose states end
/// it, as in a serial record), or of all of them.
pub(crate) fn assemble(r: &mut SimResult, sink: RowSink, mut blocks: Vec<Block>) -> Result<()> {
    let k = r.t.len();
    blocks.sort_by_key(|b| b.chunk);
    // the chunks recorded in order from the first, up to a failing one or a gap
    let mut next = 0;
    let mut failure = None;
    for b in blocks {
        if b.chunk * CHUNK != next {
            break;
        }
        match b.written {
            Ok(rows) => next += rows,
            Err(f) => {
                failure = Some(f);
                break;
            }
        }
    }
    // SAFETY: `r` is the sink's result, its full columns untouched since the sink was
    // made, and rows `0..next` are those of the complete chunks `0..next / CHUNK` before
    // any gap
    unsafe { sink.finish(r, next) };
    if let Some((e, part)) = failure {
        // the failing sample's states end the record
        let done = part.tau.rows();
        r.append_full(part);
        keep_states(r, next + done + 1);
        return Err(e);
    }
    if next != k {
        // a recording thread panicked with its chunk
        keep_states(r, next + 1);
        return Err(Error::Integration {
            reason: format!("internal: the recording stopped at sample {next} of {k}"),
        });
    }
    Ok(())
}
