//! A covariance run of a calibration (thesis eq. 2.6–2.13): the grid ([`super::grid`]) over
//! the fixture's measurement schedule and the profile's breaks, every step's Φ and Q at the
//! reference kinematics of its midpoint, composed into each interval, propagated and updated at
//! each measurement ([`CovarianceLoop`]). A profile decided as the filter runs
//! ([`DecidedProfile`]) decides at t = 0 and after every measurement.

use crate::filter::grid::breakpoints;
use crate::filter::propagate::{propagate_structured, PropagateWorkspace};
use crate::filter::update::{update_considering, Update, UpdateWorkspace};
use crate::filter::{CalibrationRecord, FilterConfig, FilterError, System};
use crate::maneuver::AttitudeProfile;
use crate::model::dynamics::{NavTransition, StepWorkspace};
use crate::model::kinematics::Kinematics;
use crate::model::measurement::Measurement;
use crate::model::state::NAV_DIM;
use crate::numerics::steps_in_span;
use nalgebra::DMatrix;

/// Hooks into a run, for analyses that need more than the recorded 1σ (`Send`, so that a run
/// can move to a pool thread; see [`DecidedProfile::decides_in_parallel`]).
pub trait FilterObserver: Send {
    /// The transition of the interval that ends at the measurement at `t_end_s`, just before
    /// the covariance is propagated with it (for analyses that compose `Φ(tᵢ, t₀)`).
    fn on_interval(&mut self, _t_end_s: f64, _transition: &NavTransition) {}
    /// After the update with `meas` at `t_s`, with the prior and posterior covariance.
    fn on_update(
        &mut self,
        _t_s: f64,
        _meas: &dyn Measurement,
        _p_prior: &DMatrix<f64>,
        _p_post: &DMatrix<f64>,
    ) {
    }
    /// Whether the run should stop: asked after every update, a `true` ends the run with
    /// [`FilterError::Cancelled`].
    fn stop_requested(&self) -> bool {
        false
    }
}

/// An observer that does nothing.
pub struct NoObserver;
impl FilterObserver for NoObserver {}

/// What a profile decided as the filter runs is told at each decision point.
pub struct DecisionContext<'a> {
    /// Now: 0 or the time of the fix just processed.
    pub t_s: f64,
    /// The next decision point (the next measurement), or `None` after the last one.
    pub next_t_s: Option<f64>,
    /// The measurement taken there (the first, if several are).
    pub next_measurement: Option<&'a dyn Measurement>,
    /// The covariance after the update at `t_s`.
    pub p: &'a DMatrix<f64>,
    /// The physical system the filter runs on.
    pub system: &'a System,
}

/// A profile whose motion is decided as the filter runs (the greedy optimal slew): the
/// filter asks it at t = 0 and after every measurement, with the covariance and the system, to
/// decide the motion up to the next measurement, before it propagates that interval.
pub trait DecidedProfile: Send {
    /// The motion decided so far.
    fn profile(&self) -> &dyn AttitudeProfile;
    /// Decide the motion over `[ctx.t_s, ctx.next_t_s]` (after the last measurement: to the
    /// end). An error ends the run.
    fn decide(&mut self, ctx: &DecisionContext<'_>) -> Result<(), FilterError>;
    /// Whether [`DecidedProfile::decide`] does parallel (rayon) work. The filter then runs
    /// the whole calibration on a pool thread, so that each decision's parallel loop starts
    /// from a worker and the caller's thread is put to sleep once, not at every decision.
    fn decides_in_parallel(&self) -> bool {
        false
    }
}

/// A profile fixed in advance, as a [`DecidedProfile`] that decides nothing (for callers that
/// run either kind).
pub struct Fixed<'a>(pub &'a dyn AttitudeProfile);

impl DecidedProfile for Fixed<'_> {
    fn profile(&self) -> &dyn AttitudeProfile {
        self.0
    }
    fn decide(&mut self, _ctx: &DecisionContext<'_>) -> Result<(), FilterError> {
        Ok(())
    }
}

/// The covariance part of a filter run, shared by the covariance analysis
/// ([`run_calibration`]) and the estimator on recorded data
/// ([`crate::sim::estimate::estimate`]): the step transitions composed into the interval's
/// (no allocation), and at each measurement the interval propagated with the structured
/// product and the Joseph update.
pub struct CovarianceLoop {
    /// The covariance: after the last update, before the pending interval.
    pub p: DMatrix<f64>,
    p_prior: DMatrix<f64>,
    step: NavTransition,
    interval: NavTransition,
    step_ws: StepWorkspace,
    prop: PropagateWorkspace,
    upd: UpdateWorkspace,
    pending: bool,
    /// A unit axis (E) about which the updates never correct the attitude (a Schmidt consider
    /// state, [`update_considering`]); none by default.
    pub consider_attitude_e: Option<nalgebra::Vector3<f64>>,
}

impl CovarianceLoop {
    /// From the prior covariance `p0`.
    pub fn new(p0: DMatrix<f64>) -> Self {
        let n = p0.nrows();
        let ni = n - NAV_DIM;
        Self {
            p_prior: p0.clone(),
            p: p0,
            step: NavTransition::identity(ni),
            interval: NavTransition::identity(ni),
            step_ws: StepWorkspace::new(ni),
            prop: PropagateWorkspace::new(ni),
            upd: UpdateWorkspace::new(n),
            pending: false,
            consider_attitude_e: None,
        }
    }

    /// One step of length `dt_s` whose midpoint kinematics are `k_mid`.
    pub fn step(&mut self, system: &System, k_mid: &Kinematics, dt_s: f64) {
        system.step_transition(k_mid, dt_s, &mut self.step_ws, &mut self.step);
        self.interval.compose_after(&self.step);
        self.pending = true;
    }

    /// Propagate over the interval since the last measurement (told to `observer` first) and
    /// update with `meas` at `t_s` (told to `observer` after; [`FilterError::Cancelled`] if it
    /// then asks to stop).
    pub fn measure(
        &mut self,
        meas: &dyn Measurement,
        t_s: f64,
        observer: &mut dyn FilterObserver,
    ) -> Result<Update<'_>, FilterError> {
        observer.on_interval(t_s, &self.interval);
        propagate_structured(&mut self.p, &self.interval, &mut self.prop);
        self.interval.reset();
        self.pending = false;
        self.p_prior.copy_from(&self.p);
        let u = update_considering(
            &mut self.p,
            meas,
            t_s,
            &mut self.upd,
            self.consider_attitude_e.as_ref(),
        )?;
        observer.on_update(t_s, meas, &self.p_prior, &self.p);
        if observer.stop_requested() {
            return Err(FilterError::Cancelled);
        }
        Ok(u)
    }

    /// Propagate over the steps since the last measurement, if any, and give the covariance.
    pub fn finish(mut self) -> DMatrix<f64> {
        if self.pending {
            propagate_structured(&mut self.p, &self.interval, &mut self.prop);
        }
        self.p
    }
}

/// Run the covariance filter of one calibration flying `profile`.
pub fn run_calibration(
    system: &System,
    profile: &dyn AttitudeProfile,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    observer: &mut dyn FilterObserver,
) -> Result<CalibrationRecord, FilterError> {
    run_decided_calibration(system, &mut Fixed(profile), config, p0, observer)
}

/// Run the covariance filter of one calibration whose motion is decided as it runs.
pub fn run_decided_calibration(
    system: &System,
    profile: &mut dyn DecidedProfile,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    observer: &mut dyn FilterObserver,
) -> Result<CalibrationRecord, FilterError> {
    if profile.decides_in_parallel() {
        // On a pool thread (in place if the caller already is one).
        rayon::scope(|_| run_calibration_here(system, profile, config, p0, observer))
    } else {
        run_calibration_here(system, profile, config, p0, observer)
    }
}

fn run_calibration_here(
    system: &System,
    profile: &mut dyn DecidedProfile,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    observer: &mut dyn FilterObserver,
) -> Result<CalibrationRecord, FilterError> {
    let n = system.model.layout().dim();
    if p0.nrows() != n || p0.ncols() != n {
        return Err(FilterError::Config(format!(
            "prior covariance is {}×{}, the layout has {n} states",
            p0.nrows(),
            p0.ncols()
        )));
    }
    if !(config.step_s > 0.0 && config.duration_s > 0.0) {
        return Err(FilterError::Config(
            "duration and step must be positive".into(),
        ));
    }
    let schedule = system.fixture.schedule(config.duration_s);
    let measurements = system.fixture.measurements();
    let events = profile.profile().rate_breaks(config.duration_s);
    let grid = breakpoints(&schedule, &events, config.duration_s);
    let next_after = |from: usize| {
        grid[from..]
            .iter()
            .find(|g| !g.measurements.is_empty())
            .map(|g| (g.t_s, measurements[g.measurements[0]].as_ref()))
    };

    let n_updates: usize = grid.iter().map(|g| g.measurements.len()).sum();
    let mut times_s = Vec::with_capacity(n_updates + 1);
    let mut sigma = Vec::with_capacity(n_updates + 1);
    times_s.push(0.0);
    sigma.push(p0.diagonal().map(f64::sqrt));
    let mut run = CovarianceLoop::new(p0.clone());
    run.consider_attitude_e = config.consider_attitude_e;

    let first = next_after(0);
    profile.decide(&DecisionContext {
        t_s: 0.0,
        next_t_s: first.map(|f| f.0),
        next_measurement: first.map(|f| f.1),
        p: &run.p,
        system,
    })?;

    let mut t = 0.0;
    let mut n_steps = 0;
    let mut n_fixes = 0;
    for (gi, bp) in grid.iter().enumerate() {
        let t_end = bp.t_s;
        let steps = steps_in_span(t_end - t, config.step_s);
        let h = (t_end - t) / steps as f64;
        for i in 0..steps {
            let tm = t + (i as f64 + 0.5) * h;
            let k = system.kinematics(profile.profile(), tm);
            run.step(system, &k, h);
        }
        n_steps += steps;
        t = t_end;
        for &mi in &bp.measurements {
            run.measure(measurements[mi].as_ref(), t, observer)?;
            n_fixes += 1;
            times_s.push(t);
            sigma.push(run.p.diagonal().map(f64::sqrt));
        }
        if !bp.measurements.is_empty() {
            let next = next_after(gi + 1);
            profile.decide(&DecisionContext {
                t_s: t,
                next_t_s: next.map(|f| f.0),
                next_measurement: next.map(|f| f.1),
                p: &run.p,
                system,
            })?;
        }
    }
    let p = run.finish();
    Ok(CalibrationRecord {
        times_s,
        sigma,
        p_initial: p0,
        p_final: p,
        duration_s: config.duration_s,
        n_steps,
        n_fixes,
    })
}
