//! Calibration without a fixture (issue 25): a hand-held multi-position record, the IMU put
//! down by hand in a few dozen orientations with short rotations between, as in Tedaldi,
//! Pretto and Menegatti, ICRA 2014, "A robust and easy to implement method for IMU calibration
//! without external equipments", and its implementation imu_tk. This module owns:
//!
//! * [`detect`]: imu_tk's static detector (window variance, thresholds from the initial rest);
//! * [`batch`]: the batch fit of imu_tk's two costs, accelerometer then gyro, by
//!   Levenberg–Marquardt, with a Gauss–Newton covariance, in slewcal's state names;
//! * [`filter`]: the filter on a hand-held record: the estimator of recorded data from a
//!   gravity-only alignment of the initial rest, ZUPTs in the statics, passes that move the
//!   start's heading;
//! * [`imu_tk`]: imu_tk's `.calib` files, and the change of frame they need;
//! * [`sequence`]: random and planned hand-held sequences, as a fixture and a profile for the
//!   truth simulator and the covariance analysis;
//! * [`report`]: the batch fit as `estimate.json` and in the model's full state layout;
//! * [`suggest`]: the worst-observed states of a fitted record and the orientation to add;
//! * [`design`]: a sequence designed before recording, by the same greedy measure.
//!
//! The model fitted is that of a hand-held scenario's default `model.terms`, [`HANDHELD_TERMS`]:
//! both biases, the gyro's full scale matrix and the accelerometer's lower-triangular one (the
//! platform frame is the accelerometer triad's), imu_tk's 9 + 12 parameters.

pub mod batch;
pub mod design;
pub mod detect;
pub mod filter;
pub mod imu_tk;
pub mod report;
pub mod sequence;
pub mod suggest;

pub use batch::{fit, BatchError, BatchFit, HandheldCalibration, Site};
pub use detect::{DetectorOptions, Static};

use crate::model::dynamics::ProcessNoise;
use crate::model::earth::{Earth, Geodetic, SiteGravity};
use crate::model::instrument::{term, ErrorModel, NavPrior};
use nalgebra::Vector3;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// A MEMS IMU of the hand-held class, the errors of issue 25's checks as the prior of
/// [`HANDHELD_TERMS`]: 0.5 °/s gyro and 1 mg accelerometer biases, 1 % scale factors (the
/// scale matrices' diagonals), 1° misalignments (their other entries).
pub fn mems_model() -> ErrorModel {
    let scale = |diag: &[usize], n: usize| -> Vec<f64> {
        (0..n)
            .map(|k| if diag.contains(&k) { 0.01 } else { DEG })
            .collect()
    };
    let sigmas = [
        vec![0.5 * DEG; 3],
        vec![1e-3 * crate::model::instrument::STANDARD_GRAVITY_M_S2; 3],
        scale(&[0, 4, 8], 9),
        scale(&[0, 3, 5], 6),
    ];
    let terms = HANDHELD_TERMS
        .iter()
        .zip(sigmas)
        .map(|(name, s)| (term(name).expect("a catalogued term"), s))
        .collect();
    ErrorModel::new(NavPrior::THESIS, terms).expect("four distinct blocks")
}

/// The white noise of [`mems_model`]'s IMU: ARW 0.3 °/√h, VRW 0.1 m/s/√h.
pub fn mems_noise() -> ProcessNoise {
    ProcessNoise {
        arw_rad_sqrt_s: 0.3 * DEG / 60.0,
        vrw_m_s_sqrt_s: 0.1 / 60.0,
    }
}

/// The error terms of a hand-held calibration, in the model's state order.
pub const HANDHELD_TERMS: [&str; 4] = [
    "gyro_bias",
    "accel_bias",
    "gyro_scale_matrix",
    "accel_scale_matrix",
];

impl Site {
    /// The batch fit's site: `earth`'s gravity magnitude at `site` and the Earth rate in its
    /// NED frame.
    pub fn of(earth: &Earth, site: &Geodetic) -> Self {
        let g = SiteGravity::of(earth, site);
        let (s, c) = site.latitude_rad.sin_cos();
        Self {
            gravity_m_s2: g.magnitude_m_s2,
            omega_ie_n: Vector3::new(c, 0.0, -s) * earth.omega_e_rad_s,
        }
    }
}
