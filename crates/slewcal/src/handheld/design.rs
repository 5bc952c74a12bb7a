//! A hand-held sequence designed before recording (issue 25, item 3; `slewcal design` on a
//! hand-held scenario): the table designer's idea with free orientations instead of table
//! turns. From the first orientation, each next one is the candidate ([`super::suggest`]'s 26)
//! with the greedy measure `Σ log σ'/σ` over every state — the suggestion's measure, which
//! sums over the three worst-observed states of a nearly complete record, taken over all of
//! them, since a plan starts with every state at its prior and no single orientation moves the
//! three worst — in the information form of the batch fit: the prior's information
//! `diag(1/σ₀²)` in each stage, plus each static and the turn to it (noise-free, read through
//! the nominal calibration with the scenario's noise, [`super::suggest::information`]), the 1σ
//! the two-stage covariance of the sum ([`StageInformation`]). The planned
//! sequence of the scenario is judged the same way, for comparison. (The first static's own
//! rows are left out of both: they are the same in both.)

use super::batch::{Site, StageInformation};
use super::suggest::{candidates, information, Nominal};
use nalgebra::{DMatrix, DVector, Vector3};

/// One designed orientation.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct DesignedOrientation {
    pub orientation: String,
    /// The unit specific force in the body (the up direction).
    pub up_in_body: [f64; 3],
}

/// One state's 1σ, designed and planned.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct DesignedSigma {
    pub name: String,
    pub prior_sigma: f64,
    pub designed_sigma: f64,
    pub planned_sigma: f64,
}

/// A designed hand-held sequence (the JSON `slewcal design --json` prints on a hand-held
/// scenario).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct HandheldDesign {
    /// The orientations in order, the first the initial rest's.
    pub orientations: Vec<DesignedOrientation>,
    /// Samples per static the design assumed.
    pub static_samples: usize,
    pub states: Vec<DesignedSigma>,
    /// The largest `designed / planned` over the states.
    pub worst_ratio: f64,
}

fn sigma_of(info: &StageInformation) -> Option<DVector<f64>> {
    Some(info.covariance()?.diagonal().map(|v| v.max(0.0).sqrt()))
}

/// The greedy design (module doc): `n_orientations` from `first_up`, statics of
/// `static_samples`; `planned_ups` the scenario's planned sequence's up directions; `prior`
/// the 22 parameters' prior 1σ (the heading's last); `names` the 21 states'.
#[allow(clippy::too_many_arguments)]
pub fn design_sequence(
    nominal: &Nominal,
    site: &Site,
    prior: &DVector<f64>,
    names: &[&str],
    first_up: &Vector3<f64>,
    n_orientations: usize,
    static_samples: usize,
    planned_ups: &[Vector3<f64>],
) -> Option<HandheldDesign> {
    let n_states = names.len();
    let inv = prior.map(|s| 1.0 / (s * s));
    let i0 = StageInformation {
        accel: DMatrix::from_diagonal(&inv.rows(0, 9).into_owned()),
        gyro: DMatrix::from_diagonal(&inv.rows(9, 13).into_owned()),
        gyro_accel: DMatrix::zeros(13, 9),
    };
    let cands = candidates();
    let mut info = i0.clone();
    let mut up_last = *first_up;
    let mut orientations = vec![DesignedOrientation {
        orientation: "first: the initial rest's".into(),
        up_in_body: [first_up.x, first_up.y, first_up.z],
    }];
    for _ in 1..n_orientations {
        let sigma = sigma_of(&info)?;
        let best = cands
            .iter()
            .filter(|(_, down)| (-*down - up_last).norm() > 1e-6)
            .filter_map(|(name, down)| {
                let up = -*down;
                let trial = info.plus(&information(nominal, site, &up_last, &up, static_samples));
                let s = sigma_of(&trial)?;
                let measure: f64 = (0..n_states).map(|k| (s[k] / sigma[k]).ln()).sum();
                Some((measure, name.clone(), up, trial))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        orientations.push(DesignedOrientation {
            orientation: best.1,
            up_in_body: [best.2.x, best.2.y, best.2.z],
        });
        info = best.3;
        up_last = best.2;
    }
    let designed = sigma_of(&info)?;
    let mut planned_info = i0;
    for pair in planned_ups.windows(2) {
        planned_info = planned_info.plus(&information(
            nominal,
            site,
            &pair[0],
            &pair[1],
            static_samples,
        ));
    }
    let planned = sigma_of(&planned_info)?;
    let states: Vec<DesignedSigma> = names
        .iter()
        .enumerate()
        .map(|(k, n)| DesignedSigma {
            name: n.to_string(),
            prior_sigma: prior[k],
            designed_sigma: designed[k],
            planned_sigma: planned[k],
        })
        .collect();
    let worst_ratio = states
        .iter()
        .map(|s| s.designed_sigma / s.planned_sigma)
        .fold(0.0, f64::max);
    Some(HandheldDesign {
        orientations,
        static_samples,
        states,
        worst_ratio,
    })
}
