//! The accelerometer stage of the batch fit (the module doc of [`super`]): imu_tk's
//! magnitude cost with its analytic Jacobian, the samples it reads, and the
//! Levenberg–Marquardt call both stages share.

use super::{HandheldCalibration, StageReport, LOWER};
use crate::handheld::detect::Static;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{DMatrix, DVector, Dyn, Owned, Vector3};

pub(in crate::handheld) struct AccelProblem<'a> {
    pub(in crate::handheld) samples: &'a [Vector3<f64>],
    pub(in crate::handheld) g: f64,
    pub(in crate::handheld) weight: f64,
    pub(in crate::handheld) p: DVector<f64>,
}

impl AccelProblem<'_> {
    pub(in crate::handheld) fn calibration(&self) -> HandheldCalibration {
        HandheldCalibration::from_params(self.p.as_slice(), &[0.0; 12])
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for AccelProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.p.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let c = self.calibration();
        let m = c.m_a();
        Some(DVector::from_iterator(
            self.samples.len(),
            self.samples
                .iter()
                .map(|f| self.weight * (self.g - (m * (f - c.b_a)).norm())),
        ))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let c = self.calibration();
        let m = c.m_a();
        let mut j = DMatrix::zeros(self.samples.len(), 9);
        for (row, f) in self.samples.iter().enumerate() {
            let a = m * (f - c.b_a);
            let u = a / a.norm();
            // r = w (g − |a|): ∂r = −w uᵀ ∂a; ∂a/∂δK_ij = −M e_i a_j; ∂a/∂b = −M.
            let ut_m = m.transpose() * u;
            for (k, &(i, jj)) in LOWER.iter().enumerate() {
                j[(row, k)] = self.weight * ut_m[i] * a[jj];
            }
            for i in 0..3 {
                j[(row, 6 + i)] = self.weight * ut_m[i];
            }
        }
        Some(j)
    }
}

/// The first `n` samples of every static (imu_tk's `extractIntervalsSamples`).
pub(in crate::handheld) fn first_samples(
    f: &[Vector3<f64>],
    statics: &[Static],
    n: usize,
) -> Vec<Vector3<f64>> {
    statics
        .iter()
        .flat_map(|s| f[s.start_index..=s.end_index].iter().take(n).copied())
        .collect()
}

pub(in crate::handheld) fn static_samples(
    f: &[Vector3<f64>],
    statics: &[Static],
) -> Vec<Vector3<f64>> {
    statics
        .iter()
        .flat_map(|s| f[s.start_index..=s.end_index].iter().copied())
        .collect()
}

pub(in crate::handheld) fn termination_text(t: &TerminationReason) -> String {
    format!("{t:?}")
}

pub(in crate::handheld) fn solve<
    P: LeastSquaresProblem<f64, Dyn, Dyn, ParameterStorage = Owned<f64, Dyn>>,
>(
    problem: P,
) -> (P, StageReport) {
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    let converged = report.termination.was_successful();
    let stage = StageReport {
        converged,
        termination: termination_text(&report.termination),
        evaluations: report.number_of_evaluations,
        chi2_per_dof: 0.0,
        residuals: 0,
    };
    (problem, stage)
}

/// RMS of `|a| − |g|` over `samples` compensated with `c`.
pub(in crate::handheld) fn accel_rms(
    c: &HandheldCalibration,
    samples: &[Vector3<f64>],
    g: f64,
) -> f64 {
    let m = c.m_a();
    (samples
        .iter()
        .map(|f| ((m * (f - c.b_a)).norm() - g).powi(2))
        .sum::<f64>()
        / samples.len().max(1) as f64)
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_accelerometer_jacobian_is_the_residuals_derivative() {
        let samples: Vec<Vector3<f64>> = (0..12)
            .map(|k| {
                let a = k as f64;
                Vector3::new(a.sin(), (1.3 * a).cos(), (0.7 * a).sin() - 0.5).normalize() * 9.81
            })
            .collect();
        let p = DVector::from_vec(vec![
            0.01, -0.002, 0.003, -0.01, 0.004, 0.02, 0.05, -0.03, 0.1,
        ]);
        let mut problem = AccelProblem {
            samples: &samples,
            g: 9.8,
            weight: 3.0,
            p: p.clone(),
        };
        let j = problem.jacobian().unwrap();
        for k in 0..9 {
            let h = 1e-6;
            let mut pp = p.clone();
            pp[k] += h;
            problem.set_params(&pp);
            let rp = problem.residuals().unwrap();
            pp[k] -= 2.0 * h;
            problem.set_params(&pp);
            let rm = problem.residuals().unwrap();
            let col = (rp - rm) / (2.0 * h);
            assert!(
                (col - j.column(k)).norm() < 1e-6 * j.column(k).norm().max(1.0),
                "column {k}"
            );
        }
    }
}
