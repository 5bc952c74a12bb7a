//! The truth simulator: what a real centrifuge or rate-table run would record (thesis §2.2;
//! MODEL.md "Centrifuge fixture", "Error state", "Linearized error dynamics" for the noise).
//!
//! * **Motion.** The IMU follows the fixture's true position (eq. 2.4–2.5) and the calibration
//!   profile's platform attitude `C = C_I^E(t) C_P^I(t)`, any profile of [`crate::maneuver`]
//!   or a replayed slew file; the true inputs are `ω_IP^P` and `f^P = Cᵀ f^E`,
//!   `f^E = a + 2Ω_E×v + Ω_E×(Ω_E×x) − g(x)`.
//! * **Instrument errors.** Random constants `θ`, drawn from the prior ([`draw_truth`]) or
//!   given; each triad reads `ũ = u + δ(u, θ)`, `δ = Σ S_j(u) θ_j` over the model's terms
//!   ([`ErrorModel`]; `δ = b + E(s, m, n) u` for the thesis's).
//! * **White noise** of the scenario's velocity and angle random walks q_v (m/s/√s) and q_a
//!   (rad/√s): per sample of interval h, N(0, q²h) on an increment, N(0, q²/h) on a rate
//!   sample, so both integrate to the random walk of the covariance model's Q = q² h.
//! * **Correlated noise and quantization** ([`crate::sim::instrument_noise`]): a Gauss–Markov
//!   bias instability, a rate random walk and the rounding to an LSB of a counter, after the
//!   white noise (drawing nothing when their keys are 0).
//! * **Samples** at `sensor.rate_hz`, independent of the filter step: rates are the reading at
//!   the sample time (after an attitude jump at that time); increments are the integral of the
//!   reading over the sample interval, by 4-point Gauss–Legendre quadrature on each piece
//!   between profile breaks (events, kinks of a designed slew), exact to far below any noise.
//! * **References** at the fixture's schedule: position fixes, the true position plus N(0, σ_p²)
//!   per axis, and zero-velocity updates, the true velocity (zero) plus N(0, σ_v²) per axis, so
//!   that the filter's R is the truth's. Attitude fixes are not recorded.
//!
//! Random numbers come from a ChaCha stream chosen by (seed, run index), [`run_rng`], so a run
//! is reproducible on its own, whatever thread computes it.
//!
//! **Progress.** [`simulate_with_progress`] tells its callback after every
//! [`SIMULATE_UNIT_SAMPLES`] IMU samples and after the last one ([`simulate_units`] of them),
//! and stops at a `Break` ([`crate::progress`]).

use crate::filter::System;
use crate::maneuver::AttitudeProfile;
use crate::model::instrument::{ErrorModel, SensorInput, Triad};
use crate::model::measurement::{PositionFix, ZeroVelocity};
use crate::model::state::nav;
use crate::progress::{go_on, Cancelled, ControlFlow};
use crate::sim::instrument_noise::{InstrumentNoise, NoiseState};
use crate::sim::recorded::{Fix, ImuFormat, ImuRecord, RecordedData, Zupt};
use nalgebra::{DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;
use rand_distr::StandardNormal;

/// How the simulator samples and whether it adds noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    pub rate_hz: f64,
    pub format: ImuFormat,
    /// White noise on the readings (q_v, q_a of the system) and on the fixes (σ_p).
    pub noise: bool,
    /// The readings' correlated noise and quantization ([`crate::sim::instrument_noise`]),
    /// added when `noise` is set.
    pub instrument: InstrumentNoise,
}

/// The random stream of run `run` of seed `seed`: ChaCha12 seeded from `seed`, stream `run`.
pub fn run_rng(seed: u64, run: u64) -> ChaCha12Rng {
    let mut rng = ChaCha12Rng::seed_from_u64(seed);
    rng.set_stream(run);
    rng
}

/// One standard normal vector of three.
pub fn normal3(rng: &mut impl Rng) -> Vector3<f64> {
    Vector3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

/// A truth drawn from the prior: every state `N(0, P₀)` (one standard normal per state, in
/// layout order; the attitude's turned by [`ErrorModel::attitude_prior_factor`] where its
/// prior is not diagonal). The instrument part is the IMU's true errors; the navigation part is
/// the error of the estimator's initial state.
pub fn draw_truth(model: &ErrorModel, rng: &mut impl Rng) -> DVector<f64> {
    let sigma = model.prior_sigma();
    let normals = DVector::from_fn(sigma.len(), |_, _| rng.sample::<f64, _>(StandardNormal));
    let mut theta = sigma.component_mul(&normals);
    if model.nav_prior().attitude_axes_e.is_some() {
        let att = model.attitude_prior_factor() * normals.fixed_rows::<3>(nav::ATTITUDE_ROW);
        theta.fixed_rows_mut::<3>(nav::ATTITUDE_ROW).copy_from(&att);
    }
    theta
}

/// The true inputs of both triads at `t_s`.
pub fn true_input(system: &System, profile: &dyn AttitudeProfile, t_s: f64) -> SensorInput {
    system.kinematics(profile, t_s).input
}

/// What the triads read for true input `u` and instrument errors `theta`.
pub fn erroneous(model: &ErrorModel, u: &SensorInput, theta: &DVector<f64>) -> SensorInput {
    SensorInput {
        omega_ip_p: u.omega_ip_p + model.reading_error(Triad::Gyro, u, theta),
        f_p: u.f_p + model.reading_error(Triad::Accel, u, theta),
        omega_dot_ip_p: u.omega_dot_ip_p,
    }
}

/// 4-point Gauss–Legendre nodes and weights on [−1, 1].
const GL4: [(f64, f64); 4] = crate::numerics::gauss_legendre_rule::<4>();

/// The IMU samples of a progress unit of [`simulate_with_progress`].
pub const SIMULATE_UNIT_SAMPLES: usize = 100;

/// The index of the last IMU sample of a record of `duration_s` sampled every `h` s (the
/// first sample is index 0, at t = 0).
fn last_sample(duration_s: f64, h: f64) -> usize {
    ((duration_s / h) - 1e-9).ceil().max(3.0) as usize
}

/// How many units [`simulate_with_progress`] reports for a record of `duration_s` sampled at
/// `opts.rate_hz`: one per [`SIMULATE_UNIT_SAMPLES`] IMU samples, the last block counted even
/// when shorter.
pub fn simulate_units(duration_s: f64, opts: &SimOptions) -> u64 {
    (last_sample(duration_s, 1.0 / opts.rate_hz) + 1).div_ceil(SIMULATE_UNIT_SAMPLES) as u64
}

/// Simulate a calibration of `duration_s`: IMU samples from t = 0 to the first sample time at
/// or after `duration_s`, and the fixture's fixes up to `duration_s`.
pub fn simulate(
    system: &System,
    profile: &dyn AttitudeProfile,
    duration_s: f64,
    theta: &DVector<f64>,
    opts: &SimOptions,
    rng: &mut impl Rng,
) -> RecordedData {
    match simulate_with_progress(system, profile, duration_s, theta, opts, rng, &go_on) {
        Ok(data) => data,
        Err(Cancelled) => unreachable!("go_on never stops a run"),
    }
}

/// [`simulate`], calling `on_unit` after every [`SIMULATE_UNIT_SAMPLES`] IMU samples and after
/// the last sample ([`simulate_units`] calls); a `Break` stops the simulation there
/// ([`Cancelled`]). The callback draws no random numbers: the record is [`simulate`]'s.
pub fn simulate_with_progress(
    system: &System,
    profile: &dyn AttitudeProfile,
    duration_s: f64,
    theta: &DVector<f64>,
    opts: &SimOptions,
    rng: &mut impl Rng,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<RecordedData, Cancelled> {
    let h = 1.0 / opts.rate_hz;
    let n = last_sample(duration_s, h);
    let model = &system.model;
    let reading = |t: f64| erroneous(model, &true_input(system, profile, t), theta);
    let noise = if opts.noise {
        (system.noise.arw_rad_sqrt_s, system.noise.vrw_m_s_sqrt_s)
    } else {
        (0.0, 0.0)
    };
    let events = profile.rate_breaks(n as f64 * h);
    let mut times_s = Vec::with_capacity(n + 1);
    let mut gyro = Vec::with_capacity(n + 1);
    let mut accel = Vec::with_capacity(n + 1);
    let mut state = NoiseState::default();
    for i in 0..=n {
        let t = i as f64 * h;
        times_s.push(t);
        let (g, a, scale) = match opts.format {
            ImuFormat::Rates => {
                let r = reading(t);
                (r.omega_ip_p, r.f_p, 1.0 / h.sqrt())
            }
            ImuFormat::Increments if i == 0 => (Vector3::zeros(), Vector3::zeros(), 0.0),
            ImuFormat::Increments => {
                let t0 = t - h;
                // Pieces between the events inside (t0, t).
                let mut cuts = vec![t0];
                cuts.extend(
                    events
                        .iter()
                        .copied()
                        .filter(|e| *e > t0 + 1e-12 && *e < t - 1e-12),
                );
                cuts.push(t);
                let (mut dth, mut dv) = (Vector3::zeros(), Vector3::zeros());
                for w in cuts.windows(2) {
                    let (c, r) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
                    for (x, wt) in GL4 {
                        let s = reading(c + r * x);
                        dth += s.omega_ip_p * (wt * r);
                        dv += s.f_p * (wt * r);
                    }
                }
                (dth, dv, h.sqrt())
            }
        };
        let (g, a) = if opts.noise && scale > 0.0 {
            let (g, a) = (
                g + normal3(rng) * (noise.0 * scale),
                a + normal3(rng) * (noise.1 * scale),
            );
            if opts.instrument.is_none() {
                (g, a)
            } else {
                state.apply(&opts.instrument, h, opts.format, g, a, rng)
            }
        } else {
            (g, a)
        };
        gyro.push(g);
        accel.push(a);
        if ((i + 1) % SIMULATE_UNIT_SAMPLES == 0 || i == n) && on_unit().is_break() {
            return Err(Cancelled);
        }
    }
    // The fixture's references within the record, each its ideal value plus N(0, σ²) per
    // axis (so that the filter's R is the truth's): the position fixes, then the zero-velocity
    // updates (reference velocity zero in E). Attitude fixes are not recorded.
    let end_s = n as f64 * h + 1e-9;
    let mut recorded = |kind: &str| -> Vec<(f64, Vector3<f64>)> {
        let measurements = system.fixture.measurements();
        system
            .fixture
            .schedule(duration_s)
            .into_iter()
            .filter(|s| s.t_s <= end_s && measurements[s.measurement].kind() == kind)
            .map(|s| {
                let meas = measurements[s.measurement].as_ref();
                let sigma = if opts.noise { meas.sigma() } else { 0.0 };
                let ideal = meas.ideal_value(&system.reference_state(profile, s.t_s));
                let value = Vector3::new(ideal[0], ideal[1], ideal[2]) + normal3(rng) * sigma;
                (s.t_s, value)
            })
            .collect()
    };
    let fixes = recorded(PositionFix::KIND)
        .into_iter()
        .map(|(t_s, x_e)| Fix { t_s, x_e })
        .collect();
    let zupts = recorded(ZeroVelocity::KIND)
        .into_iter()
        .map(|(t_s, v_e)| Zupt { t_s, v_e })
        .collect();
    Ok(RecordedData {
        imu: ImuRecord {
            format: opts.format,
            times_s,
            gyro,
            accel,
        },
        fixes,
        zupts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// Simulate the default scenario's baseball stitch, seed 3, telling `on_unit`.
    fn stitch(
        on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
    ) -> (u64, Result<RecordedData, Cancelled>) {
        let scenario = Scenario::default();
        let system = scenario.system().unwrap();
        let profile = scenario.profile("baseball_stitch", &system).unwrap();
        let opts = scenario.sim_options();
        let theta = draw_truth(&system.model, &mut run_rng(3, 0));
        let units = simulate_units(scenario.calibration.duration_s, &opts);
        let data = simulate_with_progress(
            &system,
            profile.as_ref(),
            scenario.calibration.duration_s,
            &theta,
            &opts,
            &mut run_rng(3, 1),
            on_unit,
        );
        (units, data)
    }

    /// Without a break every block of samples is told once, and the record is `simulate`'s.
    #[test]
    fn prop_simulate_tells_every_block_of_samples() {
        let count = AtomicU64::new(0);
        let (units, data) = stitch(&|| {
            count.fetch_add(1, Ordering::Relaxed);
            ControlFlow::Continue(())
        });
        let data = data.unwrap();
        assert_eq!(count.into_inner(), units);
        // The default 30 s at its sample rate: 3001 samples, 31 blocks (the last of one).
        assert_eq!(data.imu.times_s.len(), 3001);
        assert_eq!(units, 31);
        let scenario = Scenario::default();
        let system = scenario.system().unwrap();
        let profile = scenario.profile("baseball_stitch", &system).unwrap();
        let theta = draw_truth(&system.model, &mut run_rng(3, 0));
        let plain = simulate(
            &system,
            profile.as_ref(),
            scenario.calibration.duration_s,
            &theta,
            &scenario.sim_options(),
            &mut run_rng(3, 1),
        );
        assert!(
            plain == data,
            "the record told its progress differs from simulate's"
        );
    }

    /// A `Break` at the fifth block stops the simulation there: no callback after it.
    #[test]
    fn prop_a_break_stops_the_simulation_at_its_block() {
        let calls = AtomicU64::new(0);
        let (units, data) = stitch(&|| {
            if calls.fetch_add(1, Ordering::Relaxed) + 1 >= 5 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        assert_eq!(data.err(), Some(Cancelled));
        assert_eq!(calls.into_inner(), 5);
        assert!(units > 5);
    }
}
