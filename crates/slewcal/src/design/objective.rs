//! The objective a maneuver is designed for: the mission index `Σ_k λ_kᵀ P_ii λ_k` at the end
//! of the calibration (thesis §6.2, Figures 6-9 and 6-10), of the missions' downrange and
//! crossrange covectors (instrument part), after one covariance run of the profile. Any
//! optimizer can call it; the study's index history is the same figure after every fix.

use crate::filter::{
    prior_covariance, run_calibration, FilterConfig, FilterError, NoObserver, System,
};
use crate::maneuver::AttitudeProfile;
use crate::mission::MissCovectors;

/// The mission index (m²) of each of `covectors` after calibrating with `profile` for
/// `config`, from the model's prior.
pub fn mission_index(
    system: &System,
    profile: &dyn AttitudeProfile,
    config: &FilterConfig,
    covectors: &[&MissCovectors],
) -> Result<Vec<f64>, FilterError> {
    let record = run_calibration(
        system,
        profile,
        config,
        prior_covariance(system),
        &mut NoObserver,
    )?;
    Ok(covectors
        .iter()
        .map(|c| c.index_m2(&system.model, &record.p_final))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// The objective is the study's mission index at the end of the calibration (the last
    /// entry of its index history, which the study computes after every fix).
    #[test]
    fn prop_objective_is_the_studys_final_index() {
        let mut scenario = Scenario::default();
        scenario.study.calibrations = vec!["baseball_stitch".into()];
        let study = crate::study::run_study(&scenario).unwrap();
        let system = scenario.system().unwrap();
        let profile = scenario.profile("baseball_stitch", &system).unwrap();
        let covectors: Vec<&MissCovectors> =
            study.missions.iter().flat_map(|m| &m.covectors).collect();
        let index = mission_index(
            &system,
            profile.as_ref(),
            &scenario.filter_config(),
            &covectors,
        )
        .unwrap();
        let history = &study.calibrations[0].index_history;
        assert_eq!(index.len(), history.len());
        for (i, h) in index.iter().zip(history) {
            let last = *h.last().unwrap();
            assert!((i - last).abs() <= 1e-12 * last, "{i} vs {last}");
        }
    }
}
