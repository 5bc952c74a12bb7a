//! A calibration in the formats neighbouring tools read: a Kalibr-style `imu.yaml` (the noise
//! model: [`kalibr_imu_yaml`]) and an imucal-style JSON of the matrices and biases
//! ([`ImucalCalibration`]). The mapping of every field is in `docs/calibration-file.md`.

use crate::model::dynamics::ProcessNoise;
use crate::sim::calibration_file::{rows, CalibrationFile, TriadCompensation};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// The Kalibr-style noise file's name.
pub const KALIBR_IMU_YAML: &str = "imu.yaml";
/// The imucal-style calibration's name.
pub const IMUCAL_JSON: &str = "imucal.json";

/// Kalibr's `imu.yaml` (flat `key: value`) of the white noise `noise` (the velocity random
/// walk is Kalibr's accelerometer_noise_density, m/s/√s = m/s²/√Hz; the angle random walk
/// its gyroscope_noise_density, rad/√s = rad/s/√Hz) of an IMU sampled at `rate_hz`
/// (update_rate). slewcal's instrument errors are random constants, so the bias random walks
/// are 0 (no bias instability is modelled), and said so in a comment.
pub fn kalibr_imu_yaml(noise: &ProcessNoise, rate_hz: f64, rostopic: &str) -> String {
    format!(
        "# Kalibr IMU noise model, written by slewcal {} from the scenario's [noise] and [sensor]\n\
         # slewcal models instrument errors as random constants: no bias random walk (0 below)\n\
         accelerometer_noise_density: {:e}  # m/s^2/sqrt(Hz), noise.vrw_m_s_sqrt_s\n\
         accelerometer_random_walk: 0.0  # m/s^3/sqrt(Hz), not modelled\n\
         gyroscope_noise_density: {:e}  # rad/s/sqrt(Hz), noise.arw_rad_sqrt_s\n\
         gyroscope_random_walk: 0.0  # rad/s^2/sqrt(Hz), not modelled\n\
         rostopic: {rostopic}\n\
         update_rate: {:?}  # Hz, sensor.rate_hz\n",
        env!("CARGO_PKG_VERSION"),
        noise.vrw_m_s_sqrt_s,
        noise.arw_rad_sqrt_s,
        rate_hz,
    )
}

/// imucal's Ferraris calibration (`FerrarisCalibrationInfo`, written by its `to_json`):
/// `a = R_a⁻¹ K_a⁻¹ (ã − b_a)`, `ω = R_g⁻¹ K_g⁻¹ (ω̃ − K_ga a − b_g)`, with K diagonal (scale)
/// and R of unit diagonal (misalignment). From slewcal's `M = (I + A)⁻¹`: `K = diag(I + A)`,
/// `R = K⁻¹ (I + A)`, so `R⁻¹ K⁻¹ = M`; K_ga is the gyro g-sensitivity G where the model has
/// it (else 0). The fields are exactly imucal's (its `from_json` passes every key but
/// `cal_type` and `_format_version` to the constructor, so any other key is refused). Units
/// are SI (rad/s, m/s²), not imucal's default deg/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct ImucalCalibration {
    pub acc_unit: String,
    pub gyr_unit: String,
    pub from_acc_unit: String,
    pub from_gyr_unit: String,
    pub comment: String,
    pub K_a: [[f64; 3]; 3],
    pub R_a: [[f64; 3]; 3],
    pub b_a: [f64; 3],
    pub K_g: [[f64; 3]; 3],
    pub R_g: [[f64; 3]; 3],
    pub K_ga: [[f64; 3]; 3],
    pub b_g: [f64; 3],
    /// [`IMUCAL_CAL_TYPE`].
    pub cal_type: String,
    /// [`IMUCAL_FORMAT_VERSION`].
    #[serde(rename = "_format_version")]
    pub format_version: String,
}

/// imucal's `CAL_TYPE` of a Ferraris calibration.
pub const IMUCAL_CAL_TYPE: &str = "Ferraris";
/// The imucal file format this export follows (imucal's `_CAL_FORMAT_VERSION`).
pub const IMUCAL_FORMAT_VERSION: &str = "2.0.0";

/// A 3 × 3 matrix, row-major.
type Rows = [[f64; 3]; 3];

/// `(K, R)` of a triad: `K R = M⁻¹`, K diagonal, R of unit diagonal.
fn scale_and_misalignment(t: &TriadCompensation) -> Option<(Rows, Rows)> {
    let i_plus_a = t.m().try_inverse()?;
    let k = Matrix3::from_diagonal(&i_plus_a.diagonal());
    let r = k.try_inverse()? * i_plus_a;
    Some((rows(&k), rows(&r)))
}

impl ImucalCalibration {
    /// The imucal form of `cal`; `None` if a triad's M is singular.
    pub fn from_calibration(cal: &CalibrationFile) -> Option<Self> {
        let (k_a, r_a) = scale_and_misalignment(&cal.accelerometer)?;
        let (k_g, r_g) = scale_and_misalignment(&cal.gyroscope)?;
        let k_ga = cal
            .nonlinear_terms
            .iter()
            .find(|t| t.block == "gyro_g_sensitivity" && t.value.len() == 9)
            // States xx, yx, zx, xy, …: column-major.
            .map(|t| std::array::from_fn(|i| std::array::from_fn(|j| t.value[3 * j + i])))
            .unwrap_or([[0.0; 3]; 3]);
        let others: Vec<&str> = cal
            .nonlinear_terms
            .iter()
            .filter(|t| t.block != "gyro_g_sensitivity")
            .map(|t| t.block.as_str())
            .collect();
        Some(ImucalCalibration {
            acc_unit: "m/s^2".into(),
            gyr_unit: "rad/s".into(),
            from_acc_unit: "m/s^2".into(),
            from_gyr_unit: "rad/s".into(),
            K_a: k_a,
            R_a: r_a,
            b_a: cal.accelerometer.bias,
            K_g: k_g,
            R_g: r_g,
            K_ga: k_ga,
            b_g: cal.gyroscope.bias,
            cal_type: IMUCAL_CAL_TYPE.into(),
            format_version: IMUCAL_FORMAT_VERSION.into(),
            comment: format!(
                "slewcal {} calibration `{}`, frame {}{}",
                cal.slewcal_version,
                cal.calibration,
                cal.frame.platform_frame.as_str(),
                if others.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; not representable here (see calibration.json): {}",
                        others.join(", ")
                    )
                }
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::instrument::{PlatformFrame, SensorInput, Triad, THESIS_TERMS};
    use crate::model::state::NAV_DIM;
    use crate::sim::calibration_file::tests::model_of;
    use crate::sim::sensor::erroneous;
    use nalgebra::{DVector, Vector3};

    fn m3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| a[i][j])
    }

    /// imucal's formula on the exported K, R, b and K_ga recovers the true input from the
    /// simulator's erroneous reading, as slewcal's own compensation does (the thesis's terms
    /// and a gyro g-sensitivity, errors of 1e-3; K_ga applied to the calibrated
    /// accelerometer reading, as imucal does).
    #[test]
    fn xval_imucal_formula_recovers_the_true_input() {
        let names: Vec<&str> = THESIS_TERMS
            .iter()
            .copied()
            .chain(["gyro_g_sensitivity"])
            .collect();
        let model = model_of(&names);
        let mut theta = DVector::from_fn(model.layout().dim(), |i, _| {
            1e-3 * (0.3 + 0.9 * i as f64).cos()
        });
        theta.rows_mut(0, NAV_DIM).fill(0.0);
        let cal = CalibrationFile::new(
            &model,
            &theta,
            &model.prior_covariance(),
            "baseball_stitch",
            PlatformFrame::Platform,
            None,
        )
        .unwrap();
        let ex = ImucalCalibration::from_calibration(&cal).unwrap();
        // The keys imucal's `FerrarisCalibrationInfo.to_json` writes, and no other
        // (imucal/calibration_info.py, imucal/ferraris_calibration_info.py).
        let value = serde_json::to_value(&ex).unwrap();
        let mut keys: Vec<&str> = value
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort_unstable();
        let mut imucal = [
            "acc_unit",
            "gyr_unit",
            "from_acc_unit",
            "from_gyr_unit",
            "comment",
            "K_a",
            "R_a",
            "b_a",
            "K_g",
            "R_g",
            "K_ga",
            "b_g",
            "cal_type",
            "_format_version",
        ];
        imucal.sort_unstable();
        assert_eq!(keys, imucal);
        assert_eq!(value["cal_type"], "Ferraris");
        assert_eq!(value["_format_version"], "2.0.0");
        assert_eq!(value["from_gyr_unit"], "rad/s");
        // K_a is diag(I + A): 1 + the change of δf_i with a unit of f_i (from the model's
        // reading error, not from M), and 0 off the diagonal; R_a has a unit diagonal.
        let zero = SensorInput::new(Vector3::zeros(), Vector3::zeros());
        for (i, row) in ex.R_a.iter().enumerate() {
            assert!((row[i] - 1.0).abs() < 1e-15, "{}", row[i]);
            let mut e = Vector3::zeros();
            e[i] = 1.0;
            let slope = model.reading_error(Triad::Accel, &SensorInput::new(e, e), &theta)
                - model.reading_error(Triad::Accel, &zero, &theta);
            for j in 0..3 {
                let expected = if i == j { 1.0 + slope[i] } else { 0.0 };
                assert!((ex.K_a[i][j] - expected).abs() < 1e-14, "K_a[{i}][{j}]");
            }
            assert_eq!(ex.K_a[i][(i + 1) % 3], 0.0);
        }
        let u = SensorInput::new(Vector3::new(0.9, -1.2, 0.4), Vector3::new(5.0, -2.0, -9.8));
        let raw = erroneous(&model, &u, &theta);
        let acc =
            (m3(&ex.K_a) * m3(&ex.R_a)).try_inverse().unwrap() * (raw.f_p - Vector3::from(ex.b_a));
        let gyr = (m3(&ex.K_g) * m3(&ex.R_g)).try_inverse().unwrap()
            * (raw.omega_ip_p - m3(&ex.K_ga) * acc - Vector3::from(ex.b_g));
        assert!((acc - u.f_p).norm() < 1e-13, "{}", acc - u.f_p);
        assert!(
            (gyr - u.omega_ip_p).norm() < 1e-14,
            "{}",
            gyr - u.omega_ip_p
        );
        // The raw readings were wrong by far more.
        assert!((raw.omega_ip_p - u.omega_ip_p).norm() > 1e-4);
        assert!(model.reading_error(Triad::Accel, &u, &theta).norm() > 1e-3);
    }

    #[test]
    fn kalibr_yaml_is_flat_key_value_of_the_noise() {
        let y = kalibr_imu_yaml(
            &ProcessNoise {
                vrw_m_s_sqrt_s: 2e-5,
                arw_rad_sqrt_s: 1e-6,
            },
            200.0,
            "/imu0",
        );
        let mut keys = Vec::new();
        for line in y.lines().filter(|l| !l.starts_with('#')) {
            let (k, v) = line.split_once(": ").unwrap();
            let v = v.split("  #").next().unwrap().trim();
            keys.push(k);
            match k {
                "accelerometer_noise_density" => assert_eq!(v.parse::<f64>().unwrap(), 2e-5),
                "gyroscope_noise_density" => assert_eq!(v.parse::<f64>().unwrap(), 1e-6),
                "update_rate" => assert_eq!(v.parse::<f64>().unwrap(), 200.0),
                "rostopic" => assert_eq!(v, "/imu0"),
                _ => assert_eq!(v.parse::<f64>().unwrap(), 0.0),
            }
        }
        assert_eq!(keys.len(), 6);
    }
}
