//! The optimized slew as a [`Designer`] (the calibration `optimized_slew`): the knots laid on
//! the run's fixture, the reorientations laid evenly over it, the starts (designed motions,
//! fixed profiles, dwells with their jumps) sampled at the knots, [`optimize_slew_with_progress`]
//! from them, and one covariance run of the motion found.

use super::{
    optimize_slew_with_progress, DesignMission, OptimizeError, OptimizeSettings, SlewStart,
};
use crate::design::{Designer, EvaluationProgress};
use crate::filter::{FilterConfig, FilterError, System};
use crate::maneuver::RateHistory;
use nalgebra::{DMatrix, Matrix3, Vector3};
use rayon::prelude::*;

/// A dwell motion (such as the six-position dwell) as a start with jumps at `reorient_times_s`:
/// its rates at the `knots`, and as jump j's rotation the attitude change `C(m_j)ᵀ C(m_{j+1})`
/// between the midpoints m of the slots either side of it (the slots run from 0 through the
/// jump times to `duration_s`). Where the dwell switches at exactly those times, the start is
/// the dwell itself.
pub fn dwell_start(
    label: &str,
    profile: &dyn crate::maneuver::AttitudeProfile,
    knots: &[f64],
    reorient_times_s: &[f64],
    duration_s: f64,
) -> SlewStart {
    let mid = |j: usize| -> f64 {
        let before = if j == 0 { 0.0 } else { reorient_times_s[j - 1] };
        let after = reorient_times_s.get(j).copied().unwrap_or(duration_s);
        0.5 * (before + after)
    };
    let c = |t: f64| profile.sample(t).c_p_to_i;
    let rotations = (0..reorient_times_s.len())
        .map(|j| {
            // A product of rotation matrices, the dwell's 180° turns among them.
            crate::maneuver::shortest_rotation_vector(&(c(mid(j)).transpose() * c(mid(j + 1))))
        })
        .collect();
    SlewStart {
        label: label.to_string(),
        rates: knots
            .iter()
            .map(|t| profile.sample(*t).omega_ip_p)
            .collect(),
        rotations: Some(rotations),
    }
}

/// The settings of [`OptimizedSlew`] that do not depend on the run (the knots are laid at
/// design time, on the run's fixture and length).
#[derive(Debug, Clone, PartialEq)]
pub struct SlewSettings {
    pub rate_limit_rad_s: f64,
    pub accel_limit_rad_s2: f64,
    /// Knot spacing (s); 0: a knot at t = 0 and at every measurement.
    pub knot_interval_s: f64,
    pub random_starts: usize,
    pub seed: u64,
    pub max_iters: u64,
    /// Ideal reorientations (known jumps), first at knots spread evenly over the run; their
    /// rotations are designed, and their times by `time_rounds` rounds of the jump-time search.
    pub reorientations: usize,
    pub time_rounds: usize,
}

/// What a design reports besides its motion (summary.json, the `design` command).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct DesignSummary {
    /// Ideal reorientations the motion applies.
    pub reorientations: usize,
    /// The index of each mission designed for (m²), in order, and their names.
    pub missions: Vec<String>,
    pub index_m2: Vec<f64>,
    /// Starts, rounds of the jump-time search that moved a jump, and objective-and-gradient
    /// evaluations over all of them.
    pub starts: usize,
    #[serde(default)]
    pub time_rounds: usize,
    pub evaluations: usize,
    /// The start the design came from.
    pub best_start: String,
    /// The starts whose descent stopped early because an evaluation failed
    /// (`StartOutcome::stopped`), as `label: reason`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stopped: Vec<String>,
}

/// The optimized slew as a [`Designer`] (the calibration `optimized_slew`): the knot
/// rates of [`super::optimize_slew`] from the starts' motions sampled at the knots (the greedy
/// slew, designed first, and fixed profiles such as the baseball stitch), then one covariance
/// run of the motion found, which the observer sees.
pub struct OptimizedSlew {
    pub c0_p_to_i: Matrix3<f64>,
    pub missions: Vec<DesignMission>,
    pub settings: SlewSettings,
    /// Designers whose motions are starts (each designed first, from the same prior; the
    /// greedy slew, and for a joint design each mission's own optimized slew).
    pub start_designers: Vec<(String, Box<dyn Designer>)>,
    /// Fixed motions that are starts.
    pub start_profiles: Vec<(String, Box<dyn crate::maneuver::AttitudeProfile>)>,
    /// Dwell motions that are starts with their jumps (the six-position dwell; [`dwell_start`]).
    pub dwell_starts: Vec<(String, Box<dyn crate::maneuver::AttitudeProfile>)>,
    motion: RateHistory,
    summary: Option<DesignSummary>,
    progress: Option<EvaluationProgress>,
}

impl OptimizedSlew {
    pub fn new(
        c0_p_to_i: Matrix3<f64>,
        missions: Vec<DesignMission>,
        settings: SlewSettings,
        start_designers: Vec<(String, Box<dyn Designer>)>,
        start_profiles: Vec<(String, Box<dyn crate::maneuver::AttitudeProfile>)>,
        dwell_starts: Vec<(String, Box<dyn crate::maneuver::AttitudeProfile>)>,
    ) -> Self {
        Self {
            c0_p_to_i,
            missions,
            settings,
            start_designers,
            start_profiles,
            dwell_starts,
            motion: RateHistory::new(0.0, c0_p_to_i, Vector3::zeros(), None),
            summary: None,
            progress: None,
        }
    }

    /// The knot times of a run: every `knot_interval_s` from 0 past the end, or t = 0 and every
    /// measurement of the fixture's schedule.
    pub fn knot_times(&self, system: &System, config: &FilterConfig) -> Vec<f64> {
        let d = config.duration_s;
        let dt = self.settings.knot_interval_s;
        if dt > 0.0 {
            let n = (d / dt - 1e-9).ceil() as usize;
            (0..=n).map(|k| k as f64 * dt).collect()
        } else {
            let mut t = vec![0.0];
            for m in system.fixture.measurement_times(d) {
                if m > t.last().copied().unwrap_or(0.0) + 1e-9 {
                    t.push(m);
                }
            }
            t
        }
    }

    /// What the design reported (after [`Designer::design`]).
    pub fn summary(&self) -> Option<&DesignSummary> {
        self.summary.as_ref()
    }
}

impl Designer for OptimizedSlew {
    fn design(
        &mut self,
        system: &System,
        config: &FilterConfig,
        p0: DMatrix<f64>,
        observer: &mut dyn crate::filter::FilterObserver,
    ) -> Result<crate::filter::CalibrationRecord, FilterError> {
        let knots = self.knot_times(system, config);
        let sample = |p: &dyn crate::maneuver::AttitudeProfile| -> Vec<Vector3<f64>> {
            knots.iter().map(|t| p.sample(*t).omega_ip_p).collect()
        };
        // The reorientations at the knots nearest (j + 1)/(N + 1) of the run.
        let n = self.settings.reorientations;
        let reorient_times_s: Vec<f64> = (0..n)
            .map(|j| {
                let target = config.duration_s * (j + 1) as f64 / (n + 1) as f64;
                knots
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
                    .unwrap_or(target)
            })
            .collect();
        // The designed starts, designed side by side (for a joint design, each mission's own
        // optimized slew: their starts share the cores).
        let designed: Vec<SlewStart> = self
            .start_designers
            .par_iter_mut()
            .map(|(label, d)| -> Result<SlewStart, FilterError> {
                d.design(system, config, p0.clone(), &mut crate::filter::NoObserver)?;
                // A designed start's own ideal jumps, where they fall at the same times.
                let jumps: Vec<(f64, Vector3<f64>)> = d
                    .motion()
                    .reorientations()
                    .iter()
                    .filter(|r| r.kind == crate::maneuver::SwitchKind::Ideal)
                    .map(|r| (r.t_s, r.rotation_p))
                    .collect();
                let same_times = jumps.len() == n
                    && jumps
                        .iter()
                        .zip(&reorient_times_s)
                        .all(|((t, _), u)| (t - u).abs() < 1e-9);
                Ok(SlewStart {
                    label: label.clone(),
                    rates: sample(d.motion()),
                    rotations: same_times.then(|| jumps.iter().map(|(_, r)| *r).collect()),
                })
            })
            .collect::<Result<_, _>>()?;
        let mut starts = designed;
        for (label, p) in &self.start_profiles {
            starts.push(SlewStart::rates(label, sample(p.as_ref())));
        }
        for (label, p) in &self.dwell_starts {
            starts.push(dwell_start(
                label,
                p.as_ref(),
                &knots,
                &reorient_times_s,
                config.duration_s,
            ));
        }
        let settings = OptimizeSettings {
            rate_limit_rad_s: self.settings.rate_limit_rad_s,
            accel_limit_rad_s2: self.settings.accel_limit_rad_s2,
            reorient_times_s,
            knot_times_s: knots,
            random_starts: self.settings.random_starts,
            seed: self.settings.seed,
            max_iters: self.settings.max_iters,
            time_rounds: self.settings.time_rounds,
        };
        let progress = self.progress.clone();
        let design = optimize_slew_with_progress(
            system,
            config,
            p0.clone(),
            self.c0_p_to_i,
            &self.missions,
            &starts,
            &settings,
            &|| match &progress {
                Some(p) => p(),
                None => std::ops::ControlFlow::Continue(()),
            },
        )
        .map_err(|e| match e {
            OptimizeError::Filter(f) => f,
            OptimizeError::Settings(s) => FilterError::Config(s),
        })?;
        self.motion = design.motion.clone();
        let record = crate::filter::run_calibration(system, &self.motion, config, p0, observer)?;
        self.summary = Some(DesignSummary {
            reorientations: design.reorientations.len(),
            missions: self.missions.iter().map(|m| m.name.clone()).collect(),
            index_m2: design.index_m2.clone(),
            starts: design.starts.len(),
            time_rounds: design.time_rounds.len(),
            evaluations: design.evaluations(),
            best_start: design.starts[design.best].label.clone(),
            stopped: design
                .starts
                .iter()
                .filter_map(|s| s.stopped.as_ref().map(|why| format!("{}: {why}", s.label)))
                .collect(),
        });
        Ok(record)
    }

    fn motion(&self) -> &RateHistory {
        &self.motion
    }

    fn design_summary(&self) -> Option<DesignSummary> {
        self.summary.clone()
    }

    /// Every evaluation, of this design's starts and of the designs that are its starts.
    fn set_progress(&mut self, on_evaluation: EvaluationProgress) {
        for (_, d) in &mut self.start_designers {
            d.set_progress(on_evaluation.clone());
        }
        self.progress = Some(on_evaluation);
    }
}
