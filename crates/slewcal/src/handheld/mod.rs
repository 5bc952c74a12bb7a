//! Calibration without a fixture (issue 25): a hand-held multi-position record, the IMU put
//! down by hand in a few dozen orientations with short rotations between, as in Tedaldi,
//! Pretto and Menegatti, ICRA 2014, "A robust and easy to implement method for IMU calibration
//! without external equipments", and its implementation imu_tk. This module owns:
//!
//! * [`detect`]: imu_tk's static detector (window variance, thresholds from the initial rest);
//! * [`batch`]: the batch fit of imu_tk's two costs, accelerometer then gyro, by
//!   Levenberg–Marquardt, with a Gauss–Newton covariance, in slewcal's state names;
//! * [`imu_tk`]: imu_tk's `.calib` files, and the change of frame they need;
//! * [`sequence`]: random and planned hand-held sequences, as a fixture and a profile for the
//!   truth simulator and the covariance analysis.
//!
//! The model fitted is that of a hand-held scenario's default `model.terms`, [`HANDHELD_TERMS`]:
//! both biases, the gyro's full scale matrix and the accelerometer's lower-triangular one (the
//! platform frame is the accelerometer triad's), imu_tk's 9 + 12 parameters.

pub mod batch;
pub mod detect;
pub mod imu_tk;
pub mod sequence;

pub use batch::{fit, BatchError, BatchFit, HandheldCalibration, Site};
pub use detect::{DetectorOptions, Static};

use crate::model::earth::{Earth, Geodetic, SiteGravity};
use nalgebra::Vector3;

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
