//! `calibration.json`: a fitted calibration as the compensation an IMU applies, for other
//! tools to read ([`CalibrationFile`]), and that compensation applied to recorded readings
//! ([`Compensator`], [`compensate_record`]). A file read from text ([`read_calibration_json`])
//! that cannot be used is refused naming the field, the line and column of its value in the
//! text ([`field::FieldPath::position_in`]) and what is allowed.
//!
//! The error model reads `ũ = u + δ(u, θ)` (MODEL.md "Instrument errors"; `δ` summed over the
//! model's terms, [`crate::model::instrument`]). Split per triad into the terms affine in the
//! triad's own input and the others, `ũ = (I + A) u + c + N(u)`, the compensation is
//!
//! `u = M (ũ − b − N(u))`, `M = (I + A)⁻¹`, `b = c`,
//!
//! exact where the triad has no nonlinear term (`N = 0`: the thesis's bias, scale factor,
//! misalignment, non-orthogonality and the scale matrices), and otherwise solved by fixed point
//! from `u = M (ũ − b)` with `N` evaluated at the compensated inputs (the accelerometer's K2
//! `K2_i f_i²`, the size effect `e_iᵀ([ω̇×] + [ω×]²) r_i`, the time offset `τ ω × f`, the gyro
//! g-sensitivity `G f`: each iteration shrinks the error by `|∂N/∂u|` ≪ 1, and it iterates until
//! the compensated input stops moving, at most 20 times). `M` and `b` come from the estimator's own affine inversion
//! ([`crate::sim::estimate::Compensation::affine_inverse`]).
//!
//! Their 1σ are those of the linearization about θ̂: `∂M/∂θ_k` by central differences of that
//! inversion, `σ² = Σ_kl J_k P_kl J_l` with P the filter's final covariance of the instrument
//! states, which the file gives in full with the state names.

mod field;
pub use field::{FieldPath, FieldStep};

use crate::model::earth::SiteGravity;
use crate::model::instrument::{term, ErrorModel, NavPrior, PlatformFrame, SensorInput, Triad};
use crate::model::state::NAV_DIM;
use crate::sim::csv::{data_err, short_number};
use crate::sim::estimate::{Compensation, Readings};
use crate::sim::recorded::{DataError, ImuFormat, ImuRecord};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The file's name, beside `estimate.json`.
pub const CALIBRATION_JSON: &str = "calibration.json";
/// The `format` of this version of the file.
pub const CALIBRATION_FORMAT: &str = "slewcal-calibration/1";
/// How a reading is compensated (the file's `compensation`).
pub const COMPENSATION_TEXT: &str = "per triad u = M (ũ − b − N(u)), ũ the reading, u the true input; \
     N the sum of nonlinear_terms' reading errors at the compensated inputs (0 where there are none, \
     then u = M (ũ − b) exactly), solved by fixed point from u = M (ũ − b)";

/// One triad's compensation `u = M (ũ − b − N(u))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TriadCompensation {
    /// What the triad reads: `omega_ip_p` (gyro, the angular rate of P relative to inertial
    /// space, in P) or `f_p` (accelerometer, the specific force in P).
    pub input: String,
    /// The unit of the input, the reading and the bias: `rad/s` or `m/s^2`.
    pub unit: String,
    /// M, row-major: `matrix[i][j]` multiplies component j of `ũ − b` into component i of u
    /// (dimensionless).
    pub matrix: [[f64; 3]; 3],
    /// 1σ of each entry of M (linearized about the estimate).
    pub matrix_sigma: [[f64; 3]; 3],
    /// b, in `unit`.
    pub bias: [f64; 3],
    /// 1σ of b.
    pub bias_sigma: [f64; 3],
}

/// A term of the model that is not affine in its triad's input: its part of N.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NonlinearTerm {
    /// The block (`accel_quadratic`, `accel_lever_arm`, `gyro_accel_time_offset`,
    /// `gyro_g_sensitivity`).
    pub block: String,
    /// The triad whose reading it corrupts: `gyroscope` or `accelerometer`.
    pub triad: String,
    /// The reading error it adds, in terms of the true inputs.
    pub reading_error: String,
    /// The SI unit of its values.
    pub unit: String,
    /// The full state names of its values, in order.
    pub states: Vec<String>,
    pub value: Vec<f64>,
    pub sigma: Vec<f64>,
}

/// One estimated instrument state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibratedState {
    pub name: String,
    pub unit: String,
    pub value: f64,
    pub sigma: f64,
}

/// The covariance of the estimated instrument states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StateCovariance {
    /// Row and column order (the names of [`CalibrationFile::states`]).
    pub states: Vec<String>,
    /// Row-major, in the states' SI units (products of them).
    pub matrix: Vec<Vec<f64>>,
}

/// The frame of the compensated inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrameDoc {
    /// `platform` (an abstract platform frame P, both triads misaligned from it) or
    /// `accelerometer` (P is the accelerometer triad's frame: no accelerometer misalignment).
    pub platform_frame: PlatformFrame,
    pub description: String,
}

/// `calibration.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// [`CALIBRATION_FORMAT`].
    pub format: String,
    pub slewcal_version: String,
    /// The calibration profile the estimate came from.
    pub calibration: String,
    /// The gravity the estimate navigated in, beside WGS-84 normal gravity at the site (files
    /// written before slewcal recorded it have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<SiteGravity>,
    pub frame: FrameDoc,
    /// [`COMPENSATION_TEXT`].
    pub compensation: String,
    /// The model's instrument blocks, in state order.
    pub model_terms: Vec<String>,
    pub gyroscope: TriadCompensation,
    pub accelerometer: TriadCompensation,
    /// The terms of N, in model order (empty for an affine model).
    pub nonlinear_terms: Vec<NonlinearTerm>,
    /// Every estimated instrument state with its 1σ.
    pub states: Vec<CalibratedState>,
    pub covariance: StateCovariance,
}

/// A calibration that cannot be formed (an `I + A` that is not invertible).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the {0} triad's estimated I + A is singular: no compensation M = (I + A)⁻¹")]
pub struct SingularTriad(pub &'static str);

fn triad_name(t: Triad) -> &'static str {
    match t {
        Triad::Gyro => "gyroscope",
        Triad::Accel => "accelerometer",
    }
}

fn reading_error_text(block: &str) -> &'static str {
    match block {
        "accel_quadratic" => "δf_i = K2_i f_i² (K2 per axis x, y, z)",
        "accel_lever_arm" => "δf_i = e_iᵀ([ω̇×] + [ω×]²) r_i for the x and y accelerometers (r_x = x_x, x_y, x_z; r_y = y_x, y_y, y_z; z is the reference point)",
        "gyro_accel_time_offset" => "δf = τ (ω × f)",
        "gyro_g_sensitivity" => "δω = G f, G[i][j] the state `_ij` (i the gyro axis, j the force axis)",
        _ => "see slewcal's model::instrument for the block",
    }
}

/// A 3 × 3 matrix as row-major arrays (the files' form).
pub(crate) fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl TriadCompensation {
    /// M as a matrix.
    pub fn m(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.matrix[i][j])
    }
}

impl CalibrationFile {
    /// The calibration of estimate `theta` (full layout) with covariance `p` (full layout) of
    /// `model`, from the profile `calibration`, in platform frame `frame`, estimated in
    /// `gravity`.
    pub fn new(
        model: &ErrorModel,
        theta: &DVector<f64>,
        p: &DMatrix<f64>,
        calibration: &str,
        frame: PlatformFrame,
        gravity: Option<SiteGravity>,
    ) -> Result<CalibrationFile, SingularTriad> {
        let layout = model.layout();
        let range = layout.instrument_range();
        let n = range.len();
        let p_i = p.view((NAV_DIM, NAV_DIM), (n, n)).into_owned();
        let affine = |th: &DVector<f64>, t: Triad| {
            Compensation::new(model, th)
                .affine_inverse(t)
                .ok_or(SingularTriad(triad_name(t)))
        };
        let triad = |t: Triad| -> Result<TriadCompensation, SingularTriad> {
            let (m, c) = affine(theta, t)?;
            // J: ∂(vec M, b)/∂θ_k over the instrument states, by central differences (M is
            // an inverse, b is linear).
            let mut jac = DMatrix::zeros(12, n);
            for (col, i) in range.clone().enumerate() {
                let h = 1e-6;
                let (mut up, mut dn) = (theta.clone(), theta.clone());
                up[i] += h;
                dn[i] -= h;
                let ((mu, cu), (md, cd)) = (affine(&up, t)?, affine(&dn, t)?);
                for r in 0..9 {
                    jac[(r, col)] = (mu[(r / 3, r % 3)] - md[(r / 3, r % 3)]) / (2.0 * h);
                }
                for r in 0..3 {
                    jac[(9 + r, col)] = (cu[r] - cd[r]) / (2.0 * h);
                }
            }
            let cov = &jac * &p_i * jac.transpose();
            let sd = |r: usize| cov[(r, r)].max(0.0).sqrt();
            let (input, unit) = match t {
                Triad::Gyro => ("omega_ip_p", "rad/s"),
                Triad::Accel => ("f_p", "m/s^2"),
            };
            Ok(TriadCompensation {
                input: input.into(),
                unit: unit.into(),
                matrix: rows(&m),
                matrix_sigma: std::array::from_fn(|i| std::array::from_fn(|j| sd(3 * i + j))),
                bias: c.into(),
                bias_sigma: std::array::from_fn(|k| sd(9 + k)),
            })
        };
        let gyroscope = triad(Triad::Gyro)?;
        let accelerometer = triad(Triad::Accel)?;
        let names = layout.state_names();
        let sigma = |i: usize| p[(i, i)].max(0.0).sqrt();
        let nonlinear_terms = model
            .terms()
            .iter()
            .filter(|b| !b.term.is_affine_in_input())
            .map(|b| {
                let block = b.term.block_name();
                NonlinearTerm {
                    reading_error: reading_error_text(&block).into(),
                    block,
                    triad: triad_name(b.term.triad()).into(),
                    unit: b.term.unit().into(),
                    states: names[b.range.clone()].to_vec(),
                    value: theta.as_slice()[b.range.clone()].to_vec(),
                    sigma: b.range.clone().map(sigma).collect(),
                }
            })
            .collect();
        let states = range
            .clone()
            .map(|i| {
                let (name, unit) = layout.state(i).expect("in layout");
                CalibratedState {
                    name,
                    unit: unit.into(),
                    value: theta[i],
                    sigma: sigma(i),
                }
            })
            .collect();
        Ok(CalibrationFile {
            format: CALIBRATION_FORMAT.into(),
            slewcal_version: env!("CARGO_PKG_VERSION").into(),
            calibration: calibration.into(),
            gravity,
            frame: FrameDoc {
                platform_frame: frame,
                description: match frame {
                    PlatformFrame::Platform => {
                        "P, the platform frame of the calibration: at t = 0 the site's NED axes; both triads' misalignments are relative to it"
                    }
                    PlatformFrame::Accelerometer => {
                        "P, the accelerometer triad's frame (no accelerometer misalignment states): the gyros' misalignment is relative to the accelerometers"
                    }
                }
                .into(),
            },
            compensation: COMPENSATION_TEXT.into(),
            model_terms: model.terms().iter().map(|b| b.term.block_name()).collect(),
            gyroscope,
            accelerometer,
            nonlinear_terms,
            states,
            covariance: StateCovariance {
                states: names[range].to_vec(),
                matrix: (0..n)
                    .map(|r| (0..n).map(|c| p_i[(r, c)]).collect())
                    .collect(),
            },
        })
    }

    /// The compensation this file describes: M and b of each triad, and the nonlinear terms,
    /// each checked against the catalogue of terms (a known nonlinear block, its `triad` the
    /// block's own, one value per state); a block listed twice is refused by
    /// [`ErrorModel::new`] (its error under `nonlinear_terms`).
    pub fn compensator(&self) -> Result<Compensator, CalibrationFileError> {
        let mut terms = Vec::new();
        let mut values = Vec::new();
        for (k, nl) in self.nonlinear_terms.iter().enumerate() {
            let field = |f: &'static str| FieldPath::key("nonlinear_terms").at(k).then(f);
            let allowed = || {
                crate::model::instrument::catalogue()
                    .iter()
                    .filter(|t| !t.is_affine_in_input())
                    .map(|t| t.block_name())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let t = term(&nl.block)
                .filter(|t| !t.is_affine_in_input())
                .ok_or_else(|| CalibrationFileError::Field {
                    field: field("block"),
                    message: format!(
                        "`{}` is not a nonlinear term; allowed: {}",
                        nl.block,
                        allowed()
                    ),
                })?;
            if nl.value.len() != t.dim() {
                return Err(CalibrationFileError::Field {
                    field: field("value"),
                    message: format!(
                        "{} values; allowed: exactly {} (one per state of `{}`)",
                        nl.value.len(),
                        t.dim(),
                        nl.block
                    ),
                });
            }
            let triad = triad_name(t.triad());
            if nl.triad != triad {
                return Err(CalibrationFileError::Field {
                    field: field("triad"),
                    message: format!(
                        "`{}`; allowed: `{triad}` (the triad `{}` corrupts)",
                        nl.triad, nl.block
                    ),
                });
            }
            values.extend_from_slice(&nl.value);
            let d = t.dim();
            terms.push((t, vec![1.0; d]));
        }
        let nonlinear = if terms.is_empty() {
            None
        } else {
            let model = ErrorModel::new(NavPrior::THESIS, terms).map_err(|e| {
                CalibrationFileError::Field {
                    field: FieldPath::key("nonlinear_terms"),
                    message: e.to_string(),
                }
            })?;
            let mut theta = DVector::zeros(model.layout().dim());
            theta
                .rows_mut(NAV_DIM, values.len())
                .copy_from_slice(&values);
            Some((model, theta))
        };
        Ok(Compensator {
            m: [self.gyroscope.m(), self.accelerometer.m()],
            b: [
                Vector3::from(self.gyroscope.bias),
                Vector3::from(self.accelerometer.bias),
            ],
            nonlinear,
        })
    }
}

/// A `calibration.json` that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationFileError {
    /// Where in the text (line, column and field), and what: text that is not JSON of the
    /// file's form, or a field's value that cannot be used.
    #[error("{0}")]
    At(DataError),
    /// A field's value that cannot be used, with no text to place it in (a file built in
    /// memory: [`CalibrationFile::compensator`]).
    #[error("`{field}`: {message}")]
    Field { field: FieldPath, message: String },
}

impl CalibrationFileError {
    /// This error placed in `text`, the file it came from: a [`Self::Field`] becomes
    /// [`Self::At`] the line and column where the field's value starts (unchanged where the
    /// text has no such field).
    pub fn located_in(self, text: &str) -> Self {
        match self {
            CalibrationFileError::Field { field, message } => match field.position_in(text) {
                Some((line, column)) => CalibrationFileError::At(data_err(
                    line,
                    column,
                    Some(&field.to_string()),
                    message,
                )),
                None => CalibrationFileError::Field { field, message },
            },
            e => e,
        }
    }
}

/// `value`, a 1σ at `field`, if it is at least 0.
fn check_sigma(field: FieldPath, value: f64) -> Result<(), CalibrationFileError> {
    if value >= 0.0 {
        return Ok(());
    }
    Err(CalibrationFileError::Field {
        field,
        message: format!("{}; allowed: ≥ 0 (a 1σ)", short_number(value)),
    })
}

impl CalibrationFile {
    /// The checks of the file's values that do not need the compensation: its `format`,
    /// every 1σ at least 0, and the covariance square, one row and column per name of
    /// `covariance.states`.
    pub fn check(&self) -> Result<(), CalibrationFileError> {
        if self.format != CALIBRATION_FORMAT {
            return Err(CalibrationFileError::Field {
                field: FieldPath::key("format"),
                message: format!("`{}`; allowed: `{CALIBRATION_FORMAT}`", self.format),
            });
        }
        for (name, triad) in [
            ("gyroscope", &self.gyroscope),
            ("accelerometer", &self.accelerometer),
        ] {
            let at = FieldPath::key(name);
            for (i, row) in triad.matrix_sigma.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    check_sigma(at.then("matrix_sigma").at(i).at(j), *v)?;
                }
            }
            for (i, v) in triad.bias_sigma.iter().enumerate() {
                check_sigma(at.then("bias_sigma").at(i), *v)?;
            }
        }
        for (k, nl) in self.nonlinear_terms.iter().enumerate() {
            for (i, v) in nl.sigma.iter().enumerate() {
                check_sigma(
                    FieldPath::key("nonlinear_terms").at(k).then("sigma").at(i),
                    *v,
                )?;
            }
        }
        for (k, st) in self.states.iter().enumerate() {
            check_sigma(FieldPath::key("states").at(k).then("sigma"), st.sigma)?;
        }
        let n = self.covariance.states.len();
        let matrix = FieldPath::key("covariance").then("matrix");
        if self.covariance.matrix.len() != n {
            return Err(CalibrationFileError::Field {
                field: matrix,
                message: format!(
                    "{} rows; allowed: exactly {n} (one per name of `covariance.states`)",
                    self.covariance.matrix.len()
                ),
            });
        }
        for (i, row) in self.covariance.matrix.iter().enumerate() {
            if row.len() != n {
                return Err(CalibrationFileError::Field {
                    field: matrix.at(i),
                    message: format!(
                        "{} entries; allowed: exactly {n} (one per name of `covariance.states`)",
                        row.len()
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Read a `calibration.json` text and form its compensation ([`parse_calibration_json`], then
/// [`CalibrationFile::compensator`]): an error names the field, its line and column, and what
/// is allowed.
pub fn read_calibration_json(
    text: &str,
) -> Result<(CalibrationFile, Compensator), CalibrationFileError> {
    let file = parse_calibration_json(text)?;
    let compensator = file.compensator().map_err(|e| e.located_in(text))?;
    Ok((file, compensator))
}

/// Parse a `calibration.json` text and [`CalibrationFile::check`] it: an error names the line,
/// the column and the field.
pub fn parse_calibration_json(text: &str) -> Result<CalibrationFile, CalibrationFileError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let file: CalibrationFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        CalibrationFileError::At(data_err(
            inner.line(),
            inner.column(),
            (path != ".").then_some(path.as_str()),
            inner.to_string(),
        ))
    })?;
    file.check().map_err(|e| e.located_in(text))?;
    Ok(file)
}

/// A calibration ready to apply ([`CalibrationFile::compensator`]).
#[derive(Debug)]
pub struct Compensator {
    /// M of the gyro and the accelerometer triad.
    m: [Matrix3<f64>; 2],
    b: [Vector3<f64>; 2],
    /// The nonlinear terms as a model of their own, with their values.
    nonlinear: Option<(ErrorModel, DVector<f64>)>,
}

impl Compensator {
    /// Whether a nonlinear term reads the angular acceleration (the size effect).
    pub fn reads_angular_acceleration(&self) -> bool {
        self.nonlinear
            .as_ref()
            .is_some_and(|(m, _)| m.reads_angular_acceleration())
    }

    /// The true inputs of readings `raw` (its `omega_dot_ip_p` the angular acceleration, which
    /// only the size effect reads): `u = M (ũ − b − N(u))`.
    pub fn apply(&self, raw: &SensorInput) -> SensorInput {
        let affine = |n_g: Vector3<f64>, n_a: Vector3<f64>| SensorInput {
            omega_ip_p: self.m[0] * (raw.omega_ip_p - self.b[0] - n_g),
            f_p: self.m[1] * (raw.f_p - self.b[1] - n_a),
            omega_dot_ip_p: raw.omega_dot_ip_p,
        };
        let mut u = affine(Vector3::zeros(), Vector3::zeros());
        if let Some((model, theta)) = &self.nonlinear {
            // Each iteration shrinks the error by |∂N/∂u| (2 K2 f, τ ω, …, ≪ 1): until it
            // stops moving, at most 20.
            for _ in 0..20 {
                let next = affine(
                    model.reading_error(Triad::Gyro, &u, theta),
                    model.reading_error(Triad::Accel, &u, theta),
                );
                let moved = (next.omega_ip_p - u.omega_ip_p).norm() + (next.f_p - u.f_p).norm();
                u = next;
                if moved <= 1e-15 * (1.0 + u.omega_ip_p.norm() + u.f_p.norm()) {
                    break;
                }
            }
        }
        u
    }
}

/// The IMU record `imu` compensated with `comp`, in its own format. Rates are compensated
/// sample by sample; increments as their interval's mean rate (`Δθ/Δt`, `Δv/Δt`), which is
/// exact for the affine part (`M (Δũ − b Δt)`) and of the interval's mean for the nonlinear
/// terms (the first row, whose increment no reader integrates, is left as it is). Where
/// the size effect reads ω̇, it is the estimator's: the derivative of the interpolated raw
/// gyro reading ([`Readings::raw`], no breaks), at the sample or the interval's midpoint.
pub fn compensate_record(comp: &Compensator, imu: &ImuRecord) -> ImuRecord {
    let t = &imu.times_s;
    let n = t.len();
    let dt = |k: usize| -> f64 {
        match (imu.format, k) {
            (ImuFormat::Rates, _) => 1.0,
            (ImuFormat::Increments, 0) => 0.0,
            (ImuFormat::Increments, _) => t[k] - t[k - 1],
        }
    };
    let readings = (comp.reads_angular_acceleration() && n >= 2)
        .then(|| Readings::new(imu, &[]).with_angular_acceleration(true));
    let mut out = imu.clone();
    for (k, &tk) in t.iter().enumerate() {
        let h = dt(k);
        if imu.format == ImuFormat::Increments && h <= 0.0 {
            continue;
        }
        // The time of the rate: the sample's, or the interval's midpoint.
        let time = match imu.format {
            ImuFormat::Rates => tk,
            ImuFormat::Increments => tk - 0.5 * h,
        };
        let omega_dot = readings.as_ref().map_or(Vector3::zeros(), |r| {
            r.raw(time, r.locate(time)).omega_dot_ip_p
        });
        let u = comp.apply(&SensorInput {
            omega_ip_p: imu.gyro[k] / h,
            f_p: imu.accel[k] / h,
            omega_dot_ip_p: omega_dot,
        });
        out.gyro[k] = u.omega_ip_p * h;
        out.accel[k] = u.f_p * h;
    }
    out
}

/// The JSON Schema of `calibration.json`, generated from [`CalibrationFile`] (committed as
/// `docs/schemas/calibration.schema.json`; a test keeps the two equal).
pub fn calibration_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(CalibrationFile)).expect("a schema serializes")
}

#[cfg(test)]
pub(crate) mod tests;
