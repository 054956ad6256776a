//! The loop of a run with a [`Plant`] or sampled control.
//!
//! - **Sampled control** (`control_rate = r`): at every sample `t_k = k/r` the F/T sensor
//!   reads the true contact wrench at the state reached (with the torque in force until
//!   then), the controller gets it ([`hfmc_core::control::HybridController::set_measured_wrench`]) and steps;
//!   its torque is applied `delay` samples later (the first torque until then) and held
//!   over the sample (zero-order hold). Each sample is a declared discontinuity: the
//!   integrator runs from sample to sample and restarts at each (Dormand–Prince keeps its
//!   step size across a sample, Adams restarts at order 1; after an event both start
//!   cold). The plant's right-hand side does not depend on time without a disturbance, so
//!   the evaluation at a step's end (one ulp inside the sample), the sensor reading at the
//!   sample, the event check and the next start's derivative at the same state share one
//!   evaluation per torque. At `t = 0` the controller
//!   steps once without a reading, the sensor then reads the wrench under that torque and
//!   the controller steps again with it (a sensor that was on before the run). An output
//!   time on a sample is recorded after the sample (the new command, the new reading, and
//!   the phase after an event at that instant).
//! - **Continuous control** (`control_rate = None`, the paper's): the controller is
//!   evaluated inside the right-hand side; it gets no sensor reading (the readings are
//!   only recorded, at the output times).
//! - **Events** (unilateral contact): after every accepted step the event function is
//!   checked at the step's end: in contact the normal force `λ_n`, in flight the gap. A
//!   sign change (`λ_n < 0`; gap `≤ 0`, or a gap still `≤ 0` with the tool moving in) is
//!   located on the integrator's dense output by the Illinois method to a bracket of
//!   [`EVENT_TIME_TOL`] (1e-10 s), the state there is taken from the dense output, and the
//!   integration restarts there in the new phase (after the impact map at touch-down).
//!   The same test runs at the start of every interval (a new torque may pull the tool off
//!   at once). More than [`MAX_EVENTS_PER_INTERVAL`] events between two stops is an error
//!   (chattering).
//! - **Cone check**: at every control sample in contact, the contact parameters are
//!   checked against the constraint's wrench cone ([`ConeCheck`]); in the unilateral case
//!   the normal row is enforced by lift-off, the other rows (tilting moments for a disc)
//!   are only reported.

use std::sync::Arc;

use nalgebra::{DVector, Vector6};

use hfmc_core::cone::cone_margin;
use hfmc_core::constrained::ConstrainedRobot;
use hfmc_core::constraints::Constraint;
use hfmc_core::control::{ControlOutput, JointReference};

use super::contact::{Phase, PlantSystem};
use super::sensor::FtSensor;
use super::{BOUNCE_SPEED, ContactModel, Plant};
use crate::error::{Error, Result};
use crate::integrators::{Adams, Dopri5, IntegrationError, OdeSystem, RhsError, Rk23, Stats};
use crate::simulation::{JointReferenceSource, SolverSample};
use crate::task::{BoxedController, TaskReference};

/// Times closer than this (s) are one instant (a control sample `k·h` and a breakpoint
/// or output time computed another way).
const SAME_TIME: f64 = 1e-12;
/// Width of the time bracket an event is located to (s).
pub const EVENT_TIME_TOL: f64 = 1e-10;
/// The most events between two consecutive stops (samples, discontinuities).
pub const MAX_EVENTS_PER_INTERVAL: usize = 100;
/// A tool in flight whose gap is `≤ 0` touches down when its normal rate is below
/// `−NORMAL_RATE_TOL` (m/s): right after a lift-off the rate is 0 to round-off.
pub const NORMAL_RATE_TOL: f64 = 1e-9;

/// What happened at an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// The normal force would have become negative: the tool left the surface.
    LiftOff,
    /// The gap reached zero: the tool hit the surface.
    TouchDown,
}

impl EventKind {
    /// `"lift_off"` or `"touch_down"`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::LiftOff => "lift_off",
            Self::TouchDown => "touch_down",
        }
    }
}

/// One event of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantEvent {
    /// Its time (s), located to [`EVENT_TIME_TOL`].
    pub t: f64,
    /// Lift-off or touch-down.
    pub kind: EventKind,
    /// The normal rate `(E_q q̇)_1` just before (m/s; at a touch-down the impact speed).
    pub normal_rate_before: f64,
    /// The normal rate just after (after the impact map at a touch-down).
    pub normal_rate_after: f64,
}

/// The wrench-cone check at the control samples in contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConeCheck {
    /// Samples checked (in contact).
    pub samples: usize,
    /// Of those, samples where `λ` was outside the cone (`cone_margin < 0`).
    pub outside: usize,
    /// The smallest margin seen (`+∞` before any check).
    pub worst_margin: f64,
    /// Time of the worst margin.
    pub worst_t: f64,
}

/// The stepwise interface of the integrators (see [`Adams::begin_segment`]).
pub(crate) trait Stepwise {
    fn begin_segment(
        &mut self,
        t0: f64,
        y0: &[f64],
        t_stop: f64,
    ) -> std::result::Result<(), IntegrationError>;
    fn begin_segment_keeping_step(
        &mut self,
        t0: f64,
        y0: &[f64],
        t_stop: f64,
    ) -> std::result::Result<(), IntegrationError>;
    fn step_segment<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
    ) -> std::result::Result<f64, IntegrationError>;
    fn dense_output(&self, t: f64, out: &mut [f64]);
    fn state(&self) -> &[f64];
    fn statistics(&self) -> &Stats;
}

macro_rules! stepwise {
    ($t:ty) => {
        impl Stepwise for $t {
            fn begin_segment(
                &mut self,
                t0: f64,
                y0: &[f64],
                t_stop: f64,
            ) -> std::result::Result<(), IntegrationError> {
                <$t>::begin_segment(self, t0, y0, t_stop)
            }
            fn begin_segment_keeping_step(
                &mut self,
                t0: f64,
                y0: &[f64],
                t_stop: f64,
            ) -> std::result::Result<(), IntegrationError> {
                <$t>::begin_segment_keeping_step(self, t0, y0, t_stop)
            }
            fn step_segment<S: OdeSystem + ?Sized>(
                &mut self,
                sys: &mut S,
            ) -> std::result::Result<f64, IntegrationError> {
                <$t>::step_segment(self, sys)
            }
            fn dense_output(&self, t: f64, out: &mut [f64]) {
                <$t>::dense_output(self, t, out)
            }
            fn state(&self) -> &[f64] {
                <$t>::y(self)
            }
            fn statistics(&self) -> &Stats {
                <$t>::stats(self)
            }
        }
    };
}
stepwise!(Adams);
stepwise!(Dopri5);
stepwise!(Rk23);

/// The plant, the controller on its model, the reference and the sensor: the system the
/// loop integrates (an [`OdeSystem`] in `z = (q, q̇)`).
pub struct PlantLoop {
    sys: ConstrainedRobot<Arc<dyn Constraint>>,
    controller: BoxedController,
    reference: TaskReference,
    plant: PlantSystem,
    sensor: FtSensor,
    unilateral: bool,
    restitution: f64,
    period: Option<f64>,
    delay: usize,
    queue: Vec<DVector<f64>>,
    samples_taken: usize,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    measured: Vector6<f64>,
    cone: ConeCheck,
}

impl PlantLoop {
    /// Couples the parts. `control_rate` (Hz, finite and > 0) or `None` (continuous);
    /// `delay` in samples (0 without a rate).
    ///
    /// # Errors
    /// [`hfmc_core::Error::InvalidParameter`] for a bad rate, a delay without a rate or
    /// over 1000 samples, and the plant's own checks.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sys: ConstrainedRobot<Arc<dyn Constraint>>,
        controller: BoxedController,
        reference: TaskReference,
        plant_robot: ConstrainedRobot<Arc<dyn Constraint>>,
        plant: &Plant,
        gamma: f64,
        control_rate: Option<f64>,
        delay: usize,
    ) -> Result<Self> {
        let bad = |what: &str, reason: String| -> Error {
            hfmc_core::Error::InvalidParameter {
                what: what.into(),
                reason,
            }
            .into()
        };
        let period = match control_rate {
            None if delay > 0 => {
                return Err(bad(
                    "delay",
                    format!("is {delay} samples, but there is no control_rate"),
                ));
            }
            None => None,
            Some(r) if r.is_finite() && r > 0.0 => Some(1.0 / r),
            Some(r) => {
                return Err(bad(
                    "control_rate",
                    format!("is {r}, must be finite and > 0 Hz"),
                ));
            }
        };
        if delay > 1000 {
            return Err(bad("delay", format!("is {delay} samples, at most 1000")));
        }
        let n = sys.dof();
        Ok(Self {
            plant: PlantSystem::new(plant_robot, plant, gamma)?,
            sensor: FtSensor::new(plant.sensor.clone())?,
            sys,
            controller,
            reference,
            unilateral: plant.contact == ContactModel::Unilateral,
            restitution: plant.restitution,
            period,
            delay,
            queue: vec![DVector::zeros(n); delay + 1],
            samples_taken: 0,
            q_ref: vec![0.0; n],
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            measured: Vector6::zeros(),
            cone: ConeCheck {
                worst_margin: f64::INFINITY,
                ..ConeCheck::default()
            },
        })
    }

    /// The plant.
    pub fn plant(&self) -> &PlantSystem {
        &self.plant
    }

    /// Sets the plant's phase (for tests and for a driver of its own).
    pub fn set_phase(&mut self, phase: Phase) {
        self.plant.set_phase(phase);
    }

    /// The controller.
    pub fn controller(&self) -> &BoxedController {
        &self.controller
    }

    /// The control period (s), `None` for continuous control.
    pub fn period(&self) -> Option<f64> {
        self.period
    }

    /// The wrench-cone check so far.
    pub fn cone_check(&self) -> ConeCheck {
        self.cone
    }

    /// The last sensor reading.
    pub fn measured_wrench(&self) -> &Vector6<f64> {
        &self.measured
    }

    /// The joint reference at `t` (allocation-free; the buffers of the loop).
    pub fn joint_reference_at(&mut self, t: f64) -> Result<(&[f64], &[f64], &[f64])> {
        JointReferenceSource::eval(
            &mut self.reference,
            t,
            &mut self.q_ref,
            &mut self.qd_ref,
            &mut self.qdd_ref,
        )?;
        Ok((&self.q_ref, &self.qd_ref, &self.qdd_ref))
    }

    /// What the sensor shows at an output time `t` for the true wrench `w`: the last
    /// reading under sampled control (held), a reading now under continuous control.
    pub fn reading_at(&mut self, t: f64, w: &Vector6<f64>) -> Result<Vector6<f64>> {
        if self.period.is_none() {
            self.measured = self.sensor.measure(t, w)?;
        }
        Ok(self.measured)
    }

    /// The controller's step at `(t, z)`.
    fn control(&mut self, t: f64, z: &[f64]) -> Result<&ControlOutput> {
        let n = self.sys.dof();
        JointReferenceSource::eval(
            &mut self.reference,
            t,
            &mut self.q_ref,
            &mut self.qd_ref,
            &mut self.qdd_ref,
        )?;
        let r = JointReference {
            q: &self.q_ref,
            qd: &self.qd_ref,
            qdd: &self.qdd_ref,
        };
        Ok(self.controller.step(&self.sys, t, &z[..n], &z[n..], &r)?)
    }

    /// Whether the plant's last evaluation holds at `(t, z)` under sampled control (the
    /// controller is outside the right-hand side): at the same point, or at the same state
    /// when the plant does not depend on time. The integrators evaluate a step's end and a
    /// segment's start one ulp inside the segment (the discontinuity convention), the
    /// sample, the event check and the next start at the stop itself: one evaluation.
    fn sampled_evaluation_holds(&self, t: f64, z: &[f64]) -> bool {
        self.period.is_some()
            && (self.plant.last_evaluated_at(t, z)
                || (self.plant.is_autonomous() && self.plant.last_evaluated_state(z)))
    }

    /// Evaluates controller (continuous control) and plant at `(t, z)`.
    pub fn evaluate(&mut self, t: f64, z: &[f64], dz: Option<&mut [f64]>) -> Result<()> {
        if self.sampled_evaluation_holds(t, z) {
            return match dz {
                Some(dz) => self.plant.derivative(dz),
                None => Ok(()),
            };
        }
        if self.period.is_none() {
            let n = self.sys.dof();
            hfmc_core::error::check_vector("z", z, 2 * n)?;
            self.control(t, z)?;
            self.plant
                .set_motor_torque(self.controller.output().tau.as_slice());
        }
        self.plant.evaluate(t, z, dz)
    }

    /// A control sample at `(t, z)` (sampled control): sensor, controller, delay, hold.
    fn sample(&mut self, t: f64, z: &[f64]) -> Result<()> {
        let k = self.samples_taken;
        if k == 0 {
            self.controller.set_measured_wrench(None);
            self.control(t, z)?;
            self.plant
                .set_motor_torque(self.controller.output().tau.as_slice());
        }
        if !self.sampled_evaluation_holds(t, z) {
            self.plant.evaluate(t, z, None)?;
        }
        if self.plant.phase() == Phase::Contact {
            let lambda = self.plant.data().lambda()?;
            let margin = cone_margin(self.plant.robot().constraint().cone(), lambda.as_slice())?;
            self.cone.samples += 1;
            if margin < 0.0 {
                self.cone.outside += 1;
            }
            if margin < self.cone.worst_margin {
                self.cone.worst_margin = margin;
                self.cone.worst_t = t;
            }
        }
        let w = *self.plant.contact_wrench();
        self.measured = self.sensor.measure(t, &w)?;
        self.controller.set_measured_wrench(Some(self.measured));
        self.control(t, z)?;
        let d = self.delay;
        let slot = k % (d + 1);
        self.queue[slot].copy_from(&self.controller.output().tau);
        let apply = if k >= d { (k - d) % (d + 1) } else { 0 };
        self.plant.set_motor_torque(self.queue[apply].as_slice());
        self.samples_taken += 1;
        Ok(())
    }

    /// The event function at `(t, z)` in the current phase: `λ_n` in contact, the gap in
    /// flight.
    fn event_value(&mut self, t: f64, z: &[f64]) -> Result<f64> {
        // the integrators' last right-hand side is often at the step's end already (Adams'
        // final evaluation, Dormand–Prince's FSAL stage): reuse it when (t, z) is the same
        // bit for bit
        if !self.plant.last_evaluated_at(t, z) {
            // (under sampled control `evaluate` also reuses an evaluation at the same
            // state one ulp away)
            self.evaluate(t, z, None)?;
        }
        match self.plant.phase() {
            Phase::Contact => Ok(self.plant.normal_force()),
            Phase::Free => self.plant.gap(),
        }
    }
}

impl OdeSystem for PlantLoop {
    fn dim(&self) -> usize {
        2 * self.sys.dof()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> std::result::Result<(), RhsError> {
        self.evaluate(t, y, Some(dydt)).map_err(RhsError::new)
    }
}

/// What the loop hands to the recorder at an output time.
pub(crate) struct OutputSample<'a> {
    pub t: f64,
    pub z: &'a [f64],
    pub solver: SolverSample,
}

/// The recorder of the loop's outputs: gets the loop (to evaluate what it records).
pub(crate) trait Recorder {
    fn record(&mut self, lp: &mut PlantLoop, s: OutputSample<'_>) -> Result<()>;
}

fn integration(e: IntegrationError) -> Error {
    Error::Integration {
        reason: e.to_string(),
    }
}

fn solver_sample(s: &Stats) -> SolverSample {
    SolverSample {
        step: s.last_step,
        order: s.order,
        rhs_evals: s.rhs_evals,
        rejected: s.rejected,
    }
}

/// Runs the loop from `z0` at `t = 0` over the stops (`discontinuities` and the samples)
/// to the last output time, recording at every output time. Returns the events.
pub(crate) fn drive<I: Stepwise, R: Recorder>(
    lp: &mut PlantLoop,
    integ: &mut I,
    z0: &[f64],
    outputs: &[f64],
    discontinuities: &[f64],
    events: &mut Vec<PlantEvent>,
    rec: &mut R,
) -> Result<()> {
    let t_end = outputs[outputs.len() - 1];
    // the stops: samples (flagged) and discontinuities
    let mut stops: Vec<(f64, bool)> = discontinuities
        .iter()
        .filter(|&&d| d > 0.0 && d < t_end)
        .map(|&d| (d, false))
        .collect();
    if let Some(h) = lp.period {
        let count = (t_end / h - 1e-9).ceil() as usize;
        stops.extend((1..count).map(|k| (k as f64 * h, true)));
    }
    stops.push((t_end, false));
    stops.sort_by(|a, b| a.0.total_cmp(&b.0));
    // merge stops closer than SAME_TIME (a sample on a breakpoint), keeping the sample flag
    let mut merged: Vec<(f64, bool)> = Vec::with_capacity(stops.len());
    for (t, s) in stops {
        match merged.last_mut() {
            Some(last) if (t - last.0).abs() < SAME_TIME => last.1 |= s,
            _ => merged.push((t, s)),
        }
    }
    let n2 = z0.len();
    let mut z = z0.to_vec();
    let mut ybuf = vec![0.0; n2];
    let mut yprev = vec![0.0; n2];
    let mut oi = 0;
    if lp.period.is_some() {
        lp.sample(0.0, &z)?;
    }
    let mut t = 0.0;
    let zero_stats = Stats::default();
    check_phase(lp, t, &mut z, events)?;
    while oi < outputs.len() && outputs[oi] <= t {
        rec.record(
            lp,
            OutputSample {
                t: outputs[oi],
                z: &z,
                solver: solver_sample(&zero_stats),
            },
        )?;
        oi += 1;
    }
    // after a stop where only the held torque (or nothing) changed, the integrator keeps
    // its step size (Dormand–Prince; Adams restarts cold); after an event it starts cold
    let mut keep_step = false;
    for &(b, is_sample) in &merged {
        if b <= t {
            continue;
        }
        let mut count = 0usize;
        let mut ta = t;
        'interval: loop {
            if count > MAX_EVENTS_PER_INTERVAL {
                return Err(Error::Integration {
                    reason: format!(
                        "more than {MAX_EVENTS_PER_INTERVAL} contact events in ({t}, {b}): \
                         the contact chatters"
                    ),
                });
            }
            if keep_step {
                integ.begin_segment_keeping_step(ta, &z, b)
            } else {
                integ.begin_segment(ta, &z, b)
            }
            .map_err(integration)?;
            keep_step = false;
            let mut t_prev = ta;
            yprev.copy_from_slice(&z);
            let mut g_prev = if lp.unilateral {
                lp.event_value(ta, &z)?
            } else {
                0.0
            };
            loop {
                let t_new = integ.step_segment(lp).map_err(integration)?;
                let stats = *integ.statistics();
                ybuf.copy_from_slice(integ.state());
                let mut event = None;
                if lp.unilateral {
                    let g_new = lp.event_value(t_new, &ybuf)?;
                    event = match lp.plant.phase() {
                        Phase::Contact if g_prev >= 0.0 && g_new < 0.0 => {
                            Some((EventKind::LiftOff, true))
                        }
                        Phase::Free if g_prev > 0.0 && g_new <= 0.0 => {
                            Some((EventKind::TouchDown, true))
                        }
                        Phase::Free
                            if g_new <= 0.0 && lp.plant.normal_rate()? < -NORMAL_RATE_TOL =>
                        {
                            Some((EventKind::TouchDown, false))
                        }
                        _ => None,
                    };
                    g_prev = g_new;
                }
                let t_stop = match event {
                    Some((_, true)) => {
                        let ts = locate(lp, integ, t_prev, t_new, &mut ybuf)?;
                        integ.dense_output(ts, &mut ybuf);
                        ts
                    }
                    _ => t_new,
                };
                // an output on a sample (to 1e-12 s: grids of rounded k·h) is recorded
                // after that sample (below)
                let on_sample = is_sample && t_stop >= b;
                while oi < outputs.len()
                    && if on_sample {
                        outputs[oi] < b - SAME_TIME
                    } else {
                        outputs[oi] <= t_stop
                    }
                {
                    let to = outputs[oi];
                    if to == t_stop {
                        yprev.copy_from_slice(&ybuf);
                    } else {
                        integ.dense_output(to, &mut yprev);
                    }
                    rec.record(
                        lp,
                        OutputSample {
                            t: to,
                            z: &yprev,
                            solver: solver_sample(&stats),
                        },
                    )?;
                    oi += 1;
                }
                if let Some((kind, _)) = event {
                    z.copy_from_slice(&ybuf);
                    apply_event(lp, kind, t_stop, &mut z, events)?;
                    count += 1;
                    if t_stop >= b {
                        t = b;
                        break 'interval;
                    }
                    ta = t_stop;
                    check_phase(lp, ta, &mut z, events)?;
                    continue 'interval;
                }
                if t_new >= b {
                    z.copy_from_slice(&ybuf);
                    t = b;
                    keep_step = true;
                    break 'interval;
                }
                t_prev = t_new;
                yprev.copy_from_slice(&ybuf);
            }
        }
        if is_sample {
            lp.sample(t, &z)?;
        }
        let before = events.len();
        check_phase(lp, t, &mut z, events)?;
        if events.len() != before {
            keep_step = false;
        }
        while oi < outputs.len() && outputs[oi] <= t + SAME_TIME {
            let stats = *integ.statistics();
            rec.record(
                lp,
                OutputSample {
                    t: outputs[oi],
                    z: &z,
                    solver: solver_sample(&stats),
                },
            )?;
            oi += 1;
        }
    }
    Ok(())
}

/// At the start of an interval: lift-off if `λ_n < 0` in contact, touch-down if the gap is
/// `≤ 0` with the tool moving in during flight.
fn check_phase(
    lp: &mut PlantLoop,
    t: f64,
    z: &mut [f64],
    events: &mut Vec<PlantEvent>,
) -> Result<()> {
    if !lp.unilateral {
        return Ok(());
    }
    for _ in 0..2 {
        let g = lp.event_value(t, z)?;
        let kind = match lp.plant.phase() {
            Phase::Contact if g < 0.0 => EventKind::LiftOff,
            Phase::Free if g <= 0.0 && lp.plant.normal_rate()? < -NORMAL_RATE_TOL => {
                EventKind::TouchDown
            }
            _ => return Ok(()),
        };
        apply_event(lp, kind, t, z, events)?;
    }
    Ok(())
}

fn apply_event(
    lp: &mut PlantLoop,
    kind: EventKind,
    t: f64,
    z: &mut [f64],
    events: &mut Vec<PlantEvent>,
) -> Result<()> {
    match kind {
        EventKind::LiftOff => {
            lp.evaluate(t, z, None)?;
            let rate = lp.plant.normal_rate()?;
            lp.plant.set_phase(Phase::Free);
            events.push(PlantEvent {
                t,
                kind,
                normal_rate_before: rate,
                normal_rate_after: rate,
            });
        }
        EventKind::TouchDown => {
            let (before, after) = lp.plant.impact(z, lp.restitution)?;
            let bounce = after > BOUNCE_SPEED;
            lp.plant
                .set_phase(if bounce { Phase::Free } else { Phase::Contact });
            events.push(PlantEvent {
                t,
                kind,
                normal_rate_before: before,
                normal_rate_after: after,
            });
        }
    }
    Ok(())
}

/// Locates the sign change of the event function in `(t_lo, t_hi]` on the dense output
/// (Illinois), to a bracket of [`EVENT_TIME_TOL`]; returns the bracket's right end (the
/// first time on the event's far side).
fn locate<I: Stepwise>(
    lp: &mut PlantLoop,
    integ: &I,
    t_lo: f64,
    t_hi: f64,
    buf: &mut [f64],
) -> Result<f64> {
    let contact = lp.plant.phase() == Phase::Contact;
    // the "before" side: λ_n ≥ 0 in contact, gap > 0 in flight
    let before = |g: f64| if contact { g >= 0.0 } else { g > 0.0 };
    let (mut a, mut b) = (t_lo, t_hi);
    integ.dense_output(a, buf);
    let mut ga = lp.event_value(a, buf)?;
    integ.dense_output(b, buf);
    let mut gb = lp.event_value(b, buf)?;
    if !before(ga) {
        return Ok(a);
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if b - a <= EVENT_TIME_TOL {
            break;
        }
        let mut c = if ga != gb {
            b - gb * (b - a) / (gb - ga)
        } else {
            0.5 * (a + b)
        };
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        integ.dense_output(c, buf);
        let gc = lp.event_value(c, buf)?;
        if before(gc) {
            a = c;
            ga = gc;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        }
    }
    Ok(b)
}
