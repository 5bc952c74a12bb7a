//! One pass of the estimator over a record ([`super`], "Filter" and "Passes"): the record laid
//! out once for every pass ([`Record`], [`prepare`]: its references in time order, the
//! profile's breaks, the readings, the prior and the rests), the pass itself ([`one_pass`]:
//! the strapdown, the covariance steps, the updates, the closed-loop or iterated reset, the
//! carried heading mean) and the shift of a `once` prior.

use super::grid::{jump_quaternion, profile_breaks, readings_of, Break, GridStep, GridWalk, Mark};
use super::window::{CovarianceWindow, RestReading};
use super::{
    displaced, strapdown_step, Compensation, Estimate, EstimateError, EstimateOptions,
    FixInnovation, PassPrior, PassStart, Readings,
};
use crate::filter::update::symmetrize;
use crate::filter::{CovarianceLoop, FilterError, NoObserver, System};
use crate::maneuver::AttitudeProfile;
use crate::model::earth::LocalGravity;
use crate::model::kinematics::NavState;
use crate::model::measurement::{Measurement, PositionFix, ZeroVelocity};
use crate::model::state::{nav, NAV_DIM};
use crate::progress::ControlFlow;
use crate::sim::recorded::RecordedData;
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};

/// `P[·, θ] P₀,θθ⁻¹ m_θ`: how far the estimate of every state moved because the prior's
/// mean of the instrument errors was `m` rather than 0 (the linear model's exact dependence).
fn prior_shift(
    p0: &DMatrix<f64>,
    p: &DMatrix<f64>,
    m: &DVector<f64>,
) -> Result<DVector<f64>, EstimateError> {
    let n = p.nrows();
    let ni = n - NAV_DIM;
    let p0_ii = p0.view((NAV_DIM, NAV_DIM), (ni, ni)).into_owned();
    let m_i = m.rows(NAV_DIM, ni).into_owned();
    // Scaled by its diagonal for conditioning (validated priors are positive).
    let d = DVector::from_fn(ni, |i, _| p0_ii[(i, i)].sqrt());
    let scaled = DMatrix::from_fn(ni, ni, |i, j| p0_ii[(i, j)] / (d[i] * d[j]));
    let c = scaled.cholesky().ok_or_else(|| {
        EstimateError::Data("the instrument prior P₀ is not positive definite".into())
    })?;
    let y = c.solve(&m_i.component_div(&d)).component_div(&d);
    Ok(p.columns(NAV_DIM, ni) * y)
}

/// A recorded reference: when, which measurement, what it recorded.
struct Observed<'m> {
    t_s: f64,
    meas: &'m dyn Measurement,
    y: DVector<f64>,
}

/// The fixture's measurement of a kind, for the references of that kind the data hold.
fn fixture_measurement<'s>(
    system: &'s System,
    kind: &str,
    what: &str,
) -> Result<&'s dyn Measurement, EstimateError> {
    system
        .fixture
        .measurements()
        .iter()
        .find(|m| m.kind() == kind)
        .map(|m| m.as_ref())
        .ok_or_else(|| {
            EstimateError::Data(format!(
                "the data hold {what}, but the fixture offers no {kind} measurement to use them"
            ))
        })
}

/// Keeps the composed transition of the interval that ends at a measurement.
struct LastInterval(Option<crate::model::dynamics::NavTransition>);

impl crate::filter::FilterObserver for LastInterval {
    fn on_interval(&mut self, _t_end_s: f64, t: &crate::model::dynamics::NavTransition) {
        match &mut self.0 {
            Some(kept) => kept.phi_nav.copy_from(&t.phi_nav),
            None => self.0 = Some(t.clone()),
        }
    }
}

/// What every pass over one record shares: the references in time order, the profile's breaks,
/// the readings, the start of the navigation and the reference the residual statistic is of.
pub(super) struct Record<'a> {
    observed: Vec<Observed<'a>>,
    times: Vec<f64>,
    breaks: Vec<Break>,
    readings: Readings<'a>,
    start: NavState,
    t_end_s: f64,
    /// The most numerous reference (the residual statistic's).
    primary: &'a dyn Measurement,
    /// The longest covariance step ([`EstimateOptions::covariance_step_s`]).
    covariance_step_s: f64,
    /// The site's down (E) where the heading is a consider state
    /// ([`EstimateOptions::consider_heading`]).
    consider_axis_e: Option<Vector3<f64>>,
    /// P₀ of every pass: the model's prior, or the caller's ([`super::estimate_pass_from`]).
    prior: DMatrix<f64>,
    /// Where the platform is known at rest ([`RestReading`]; the caller's), in time order.
    rests: Vec<RestReading>,
}

/// Check a record against the fixture and lay it out for the passes.
pub(super) fn prepare<'a>(
    system: &'a System,
    profile: &dyn AttitudeProfile,
    data: &'a RecordedData,
    initial_error: Option<&[f64]>,
    options: &EstimateOptions,
    pass_start: Option<PassStart<'_>>,
) -> Result<Record<'a>, EstimateError> {
    let model_p0 = crate::filter::prior_covariance(system);
    let prior = match pass_start {
        None => model_p0,
        Some(PassStart { p0, .. }) => {
            let n = model_p0.nrows();
            if p0.shape() != (n, n) || p0.iter().any(|v| !v.is_finite()) {
                return Err(EstimateError::Data(format!(
                    "the prior covariance is {}×{} (finite entries needed), the state has {n} \
                     entries",
                    p0.nrows(),
                    p0.ncols()
                )));
            }
            let ni = n - NAV_DIM;
            if p0.view((NAV_DIM, NAV_DIM), (ni, ni)) != model_p0.view((NAV_DIM, NAV_DIM), (ni, ni))
            {
                return Err(EstimateError::Data(
                    "the prior covariance's instrument block differs from the model's prior".into(),
                ));
            }
            p0.clone()
        }
    };
    // In time order, so that a covariance step finds its rest by bisection.
    let mut rests = pass_start.map_or_else(Vec::new, |p| p.rests.to_vec());
    rests.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    let imu = &data.imu;
    if imu.times_s.len() < 4
        || imu.gyro.len() != imu.times_s.len()
        || imu.accel.len() != imu.times_s.len()
    {
        return Err(EstimateError::Data(format!(
            "{} IMU samples ({} gyro, {} accel rows); at least 4 complete ones are needed",
            imu.times_s.len(),
            imu.gyro.len(),
            imu.accel.len()
        )));
    }
    let (t0, t1) = imu.span_s();
    let outside = |t: f64| t <= t0 + 1e-9 || t > t1 + 1e-9;
    if let Some(f) = data.fixes.iter().find(|f| outside(f.t_s)) {
        return Err(EstimateError::Data(format!(
            "fix at {} s is outside the IMU's time span ({t0} s, {t1} s]",
            f.t_s
        )));
    }
    if let Some(z) = data.zupts.iter().find(|z| outside(z.t_s)) {
        return Err(EstimateError::Data(format!(
            "zero-velocity update at {} s is outside the IMU's time span ({t0} s, {t1} s]",
            z.t_s
        )));
    }
    let mut observed: Vec<Observed<'_>> = Vec::with_capacity(data.fixes.len() + data.zupts.len());
    let mut fix_meas = None;
    if !data.fixes.is_empty() {
        let m = fixture_measurement(system, PositionFix::KIND, "position fixes")?;
        fix_meas = Some(m);
        observed.extend(data.fixes.iter().map(|f| Observed {
            t_s: f.t_s,
            meas: m,
            y: DVector::from_column_slice(f.x_e.as_slice()),
        }));
    }
    let mut zupt_meas = None;
    if !data.zupts.is_empty() {
        let m = fixture_measurement(system, ZeroVelocity::KIND, "zero-velocity updates")?;
        zupt_meas = Some(m);
        observed.extend(data.zupts.iter().map(|z| Observed {
            t_s: z.t_s,
            meas: m,
            y: DVector::from_column_slice(z.v_e.as_slice()),
        }));
    }
    let primary = match (fix_meas, zupt_meas) {
        (Some(_), Some(z)) if data.zupts.len() > data.fixes.len() => z,
        (Some(f), _) => f,
        (None, Some(z)) => z,
        (None, None) => {
            return Err(EstimateError::Data(
                "no reference to estimate from: the data hold no position fix and no \
                 zero-velocity update"
                    .into(),
            ))
        }
    };
    // In time order; at equal times a fix before a ZUPT (the order they were added in).
    observed.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let times: Vec<f64> = observed.iter().map(|o| o.t_s).collect();
    let breaks = profile_breaks(profile, t0, t1);
    let readings = readings_of(imu, &breaks)
        .with_angular_acceleration(system.model.reads_angular_acceleration());
    let nominal = system.reference_state(profile, t0);
    let start = match initial_error {
        Some(e) => displaced(&nominal, e),
        None => nominal,
    };
    Ok(Record {
        observed,
        times,
        breaks,
        readings,
        start,
        t_end_s: t1,
        primary,
        covariance_step_s: options.covariance_step_s,
        consider_axis_e: options
            .consider_heading
            .then(|| system.fixture.c_site_to_e() * Vector3::z()),
        prior,
        rests,
    })
}

/// One pass of the filter over the record: closed loop (`about = None`), or iterated about the
/// linearization point `about` with the prior's mean treated as `prior` says (see the module
/// doc); `on_unit` after every update.
pub(super) fn one_pass(
    system: &System,
    record: &Record<'_>,
    about: Option<&DVector<f64>>,
    prior: PassPrior,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Estimate, EstimateError> {
    let model = &system.model;
    let n = model.layout().dim();
    let (observed, readings) = (&record.observed, &record.readings);
    let mut s = record.start;
    // The compensation θ̂, and in an iterated pass the mean ε̂ = θ − θ̂ₖ₋₁ (full layout; its
    // navigation part stays zero), starting at zero: the prior is re-centred on θ̂ₖ₋₁ and its
    // pull is shifted back at the end.
    let mut theta = about.cloned().unwrap_or_else(|| DVector::zeros(n));
    let mut eps = about.map(|_| DVector::zeros(n));
    let mut last_interval = LastInterval(None);
    let mut run = CovarianceLoop::new(record.prior.clone());
    run.consider_attitude_e = record.consider_axis_e;
    let mut sigma_at_fixes = Vec::with_capacity(observed.len());
    let mut n_steps = 0;
    let mut innovations = Vec::with_capacity(observed.len());
    let mut walk = GridWalk::new(readings, &record.breaks, &record.times);
    let mut marks = Vec::new();
    let mut comp = Compensation::new(model, &theta);
    let mut window = CovarianceWindow::new(record.covariance_step_s);
    let mut gravity = LocalGravity::default();
    // The consider axis (E), where the heading is a consider state, and in an iterated pass
    // the mean of the attitude error along it that the pass carries instead of applying.
    let consider_axis = record.consider_axis_e;
    let mut heading_mean = Vector3::zeros();
    while let Some(GridStep { a, b, at, .. }) = walk.step(&mut marks) {
        let step = strapdown_step(system, readings, &comp, &mut gravity, &s, a, b, at);
        s = step.next;
        window.push(a, b, &step);
        if !marks.is_empty() || window.full() {
            window.flush(system, &comp, &record.rests, &mut run);
        }
        n_steps += 1;
        for mark in &marks {
            match *mark {
                Mark::Jump(d) => s.q_p_to_e *= jump_quaternion(d),
                Mark::Fix(k) => {
                    let o = &observed[k];
                    let mut z = o.meas.residual(&s, &o.y);
                    let u = match eps.as_ref() {
                        None => run.measure(o.meas, b, &mut NoObserver)?,
                        Some(_) => run.measure(o.meas, b, &mut last_interval)?,
                    };
                    // An iterated pass predicts the navigation error of its mean ε̂ over the
                    // interval, δx̂⁻ = Φ_ni ε̂ (+ Φ_nn of the carried heading mean, below), and
                    // updates with z − H δx̂⁻.
                    let predicted = match (eps.as_ref(), last_interval.0.as_ref()) {
                        (Some(e), Some(t)) => {
                            let mut nav_pred = t.phi_ni() * e.rows(NAV_DIM, n - NAV_DIM);
                            if consider_axis.is_some() {
                                nav_pred +=
                                    t.phi_nav.fixed_view::<NAV_DIM, 3>(0, nav::ATTITUDE_ROW)
                                        * heading_mean;
                            }
                            z -= o.meas.observation().of_navigation(&nav_pred);
                            Some(nav_pred)
                        }
                        _ => None,
                    };
                    innovations.push(FixInnovation {
                        t_s: b,
                        kind: o.meas.kind(),
                        nis: u.nis(&z),
                        innovation_cov: u.innovation_cov(),
                        z: z.clone(),
                    });
                    // δ̂ = K z = P⁻ Hᵀ S⁻¹ z (plus, iterated, the predicted δx̂⁻).
                    let mut delta = u.correction(&z);
                    if let Some(p) = &predicted {
                        let mut nav_part = delta.rows_mut(0, NAV_DIM);
                        nav_part += p;
                    }
                    // Iterated, with the heading a consider state: the attitude error's mean
                    // along the axis (the update never moves it, K's rows there are zero) is
                    // carried, not applied, so that the navigation's heading stays that of
                    // the linearization point θ̂ₖ₋₁. Applied, it would follow ε̂, which in a
                    // rest wanders along the weakly observed vertical gyro bias (with a prior
                    // of 0.05 rad/s, by 1e-2 rad/s for a minute: a heading off by a large
                    // angle, where the Earth rate's projection is no longer linear in it).
                    if let (Some(d), Some(_)) = (consider_axis, eps.as_ref()) {
                        let mut att = delta.fixed_rows_mut::<3>(nav::ATTITUDE_ROW);
                        heading_mean = d * d.dot(&att);
                        att -= heading_mean;
                    }
                    let v3 = |i: usize| Vector3::new(delta[i], delta[i + 1], delta[i + 2]);
                    s.x_e -= v3(nav::POSITION_ROW);
                    s.v_e -= v3(nav::VELOCITY_ROW);
                    s.q_p_to_e =
                        UnitQuaternion::from_scaled_axis(v3(nav::ATTITUDE_ROW)) * s.q_p_to_e;
                    match eps.as_mut() {
                        // Closed loop: the instrument estimate feeds the compensation.
                        None => {
                            for i in NAV_DIM..n {
                                theta[i] += delta[i];
                            }
                            comp = Compensation::new(model, &theta);
                        }
                        // Iterated: the mean moves, the compensation stays.
                        Some(e) => {
                            for i in NAV_DIM..n {
                                e[i] += delta[i];
                            }
                        }
                    }
                    sigma_at_fixes.push(run.p.diagonal().map(f64::sqrt));
                    if on_unit().is_break() {
                        return Err(FilterError::Cancelled.into());
                    }
                }
            }
        }
    }
    window.flush(system, &comp, &record.rests, &mut run);
    // The carried heading mean, applied at the end (it is the estimate's).
    s.q_p_to_e = UnitQuaternion::from_scaled_axis(heading_mean) * s.q_p_to_e;
    let mut p = run.finish();
    symmetrize(&mut p);
    if let Some(e) = &eps {
        theta += e;
    }
    if let (Some(m), PassPrior::Once) = (about, prior) {
        // The pass ran with the prior N(θ̂ₖ₋₁, P₀) in θ; the prior is N(0, P₀). In the linear
        // model the estimate of every state moves with the prior's mean by
        // `Cov(x, θ | data) P₀,θθ⁻¹`, exactly (θ is constant, and the navigation's prior
        // depends on θ at most through a regression `A ε + w`, which the physics keeps when the
        // mean moves), so shift by `−P[·, θ] P₀,θθ⁻¹ θ̂ₖ₋₁`.
        let shift = prior_shift(&record.prior, &p, m)?;
        for i in NAV_DIM..n {
            theta[i] -= shift[i];
        }
        // The navigation's error estimate moves by the same −shift; reset, x̂ ← x̂ − δx̂.
        s = displaced(&s, &shift.as_slice()[..NAV_DIM]);
    }
    let n_fixes = observed.len();
    // The residual statistic of the most numerous reference.
    let (residual_kind, residual_unit) = (record.primary.kind(), record.primary.unit());
    let of_kind: Vec<&FixInnovation> = innovations
        .iter()
        .filter(|f| f.kind == residual_kind)
        .collect();
    let late = &of_kind[of_kind.len() / 2..];
    Ok(Estimate {
        theta,
        p_final: p,
        sigma_at_fixes,
        nav_final: s,
        t_end_s: record.t_end_s,
        n_steps,
        n_fixes,
        residual_rms_m: (late.iter().map(|f| f.z.norm_squared() / 3.0).sum::<f64>()
            / late.len().max(1) as f64)
            .sqrt(),
        residual_kind,
        residual_unit,
        nis_mean: innovations.iter().map(|f| f.nis).sum::<f64>() / n_fixes.max(1) as f64,
        innovations,
    })
}
