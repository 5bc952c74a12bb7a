//! A hand-held sequence designed on request (`slewcal design` on a hand-held scenario, issue
//! 25): [`crate::handheld::design`] with the scenario's site, sensor rate, noise and prior,
//! as many orientations as `[handheld]` plans, statics of its mean dwell, from the planned
//! sequence's first orientation, judged against the planned sequence.

use super::StudyError;
use crate::handheld::batch::{HandheldCalibration, ACCEL_STATES, GYRO_STATES};
use crate::handheld::design::{design_sequence, HandheldDesign};
use crate::handheld::suggest::Nominal;
use crate::handheld::Site;
use crate::scenario::{Scenario, ScenarioError};
use nalgebra::{DVector, Vector3};

/// Design the scenario's hand-held sequence (module doc).
pub fn design_handheld(scenario: &Scenario) -> Result<HandheldDesign, StudyError> {
    let system = scenario.system().map_err(StudyError::Scenario)?;
    let model = &system.model;
    let names = model.layout().state_names();
    let prior_all = model.prior_sigma();
    let states: Vec<&str> = ACCEL_STATES
        .iter()
        .chain(GYRO_STATES[..12].iter())
        .copied()
        .collect();
    let mut prior = DVector::zeros(22);
    for (k, n) in states.iter().enumerate() {
        let i = names.iter().position(|m| m == n).ok_or_else(|| {
            StudyError::Scenario(ScenarioError::range(
                "model.terms",
                format!("{:?}", scenario.model.terms),
                "the hand-held terms gyro_bias, accel_bias, gyro_scale_matrix and \
                 accel_scale_matrix (the batch fit's parameters)",
            ))
        })?;
        prior[k] = prior_all[i];
    }
    // The heading's prior: the attitude prior's third axis (the site's down axis with
    // model.attitude_prior_frame = "site").
    prior[21] = scenario
        .prior
        .sigma(&crate::model::instrument::NavPrior::DECLS[2], 3)[2];
    let dt = 1.0 / scenario.sensor.rate_hz;
    let noise = &system.noise;
    let nominal = Nominal {
        calibration: HandheldCalibration::default(),
        value: DVector::zeros(22),
        sigma_gyro_rad_s: [noise.arw_rad_sqrt_s / dt.sqrt(); 3],
        sigma_accel_m_s2: noise.vrw_m_s_sqrt_s / dt.sqrt(),
        dt_s: dt,
    };
    let h = &scenario.handheld;
    let sequence = h.sequence();
    let down_s = Vector3::new(0.0, 0.0, -1.0);
    let planned_ups: Vec<Vector3<f64>> = sequence
        .orientations()
        .iter()
        .map(|c| c.transpose() * down_s)
        .collect();
    let static_samples = ((0.5 * (h.dwell_min_s + h.dwell_max_s) / dt).round() as usize).max(2);
    let site = Site::of(&scenario.earth(), &scenario.site_geodetic());
    design_sequence(
        &nominal,
        &site,
        &prior,
        &states,
        &planned_ups[0],
        h.orientations as usize,
        static_samples,
        &planned_ups,
    )
    .ok_or_else(|| {
        StudyError::Scenario(ScenarioError::range(
            "prior",
            "(the hand-held terms' priors)",
            "priors whose information can be inverted",
        ))
    })
}
