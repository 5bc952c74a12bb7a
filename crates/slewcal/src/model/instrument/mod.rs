//! Instrument error terms and the error model they compose (MODEL.md "Error state", thesis
//! §2.3 and eq. 2.15–2.17).
//!
//! A triad reading input `u` (ω_IP^P for gyros, f^P for accelerometers) is in error by
//! `δ = Σ_j S_j(u) θ_j`, a sum over the model's terms, each a block of random-constant states
//! θ_j with sensitivity `S_j = ∂δ/∂θ_j` (3 × its number of states). The thesis's terms
//! (`terms.rs`) give `δ = b + E(s, m, n) u`, `E = diag(s) + [m×] + ñ`: `∂δ/∂s = û`,
//! `∂δ/∂m = −[u×]`, `∂δ/∂b = I`, `∂δ/∂n = ũ`. The rate-table terms (`table_terms.rs`, PSINS's
//! systematic calibration) give a full gyro scale matrix δK_g (9 states), the accelerometers'
//! lower-triangular δK_a (6), K2, the size effect of the x and y accelerometers (6), the
//! gyro–accelerometer time offset (1) and a gyro g-sensitivity (9).
//!
//! A model ([`ErrorModel`]) is an ordered list of terms with their prior 1σ (per state), after
//! the navigation blocks; the state layout, F, Φ, the filter, the designer and the estimator
//! follow from it. Each term declares its block name, unit, state suffixes, display unit and
//! prior ([`PriorDecl`]: the scenario key `[prior]` takes, its default and range); two terms
//! with the same block are an error ([`ModelError`]).
//!
//! # Adding an error term
//!
//! A new term is one type implementing [`ErrorTerm`] and one line in [`catalogue`]; then a
//! scenario can list it in `model.terms` and set its prior. For example an accelerometer K3
//! nonlinearity, `δf = diag(f³) k₃` (not affine in its input, so the designer sums it per
//! step):
//!
//! ```
//! use nalgebra::Vector3;
//! use slewcal::model::instrument::{ErrorModel, ErrorTerm, NavPrior, PriorDecl, SensorInput, Triad};
//!
//! #[derive(Debug)]
//! struct AccelCubic;
//!
//! impl ErrorTerm for AccelCubic {
//!     fn triad(&self) -> Triad {
//!         Triad::Accel
//!     }
//!     fn kind(&self) -> &'static str {
//!         "cubic"
//!     }
//!     fn unit(&self) -> &'static str {
//!         "s^4/m^2"
//!     }
//!     fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
//!         for (k, col) in out.iter_mut().enumerate() {
//!             *col = Vector3::zeros();
//!             col[k] = input.f_p[k].powi(3);
//!         }
//!     }
//!     fn prior(&self) -> PriorDecl {
//!         PriorDecl {
//!             key: "accel_cubic_s4_m2",
//!             doc: "initial 1σ of the accelerometer K3 (s⁴/m²)",
//!             default: 1e-8,
//!             min: 1e-14,
//!             max: 1e-2,
//!         }
//!     }
//! }
//!
//! let model = ErrorModel::new(
//!     NavPrior::THESIS,
//!     vec![(Box::new(AccelCubic) as Box<dyn ErrorTerm>, vec![1e-8; 3])],
//! )
//! .unwrap();
//! assert_eq!(model.layout().state_names()[9], "accel_cubic_x");
//! ```

mod display;
mod table_terms;
mod terms;

pub use display::{display_unit_of, DisplayUnit, STANDARD_GRAVITY_M_S2};
pub use table_terms::{
    AccelLeverArm, AccelQuadratic, AccelScaleMatrix, GyroAccelTimeOffset, GyroGSensitivity,
    GyroScaleMatrix, PSINS_TERMS,
};
pub use terms::{catalogue, term, Bias, Misalignment, NonOrthogonality, ScaleFactor, THESIS_TERMS};

use crate::model::state::{nav, BlockDecl, StateLayout, AXES};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3x6, Vector3};
use std::fmt::Debug;
use std::ops::Range;

/// Which instrument triad a term corrupts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Triad {
    /// Gyros, reading ω_IP^P (rad/s).
    Gyro,
    /// Accelerometers, reading the specific force f^P (m/s²).
    Accel,
}

impl Triad {
    pub fn prefix(self) -> &'static str {
        match self {
            Triad::Gyro => "gyro",
            Triad::Accel => "accel",
        }
    }
}

/// The inputs of both triads at one instant, in P: the true `ω_IP^P`, `f^P` the error
/// model reads, or the readings `ω̃`, `f̃` a navigator integrates; and the angular
/// acceleration `ω̇_IP^P`, which a lever arm's tangential acceleration reads (zero where
/// the motion has none, or where a reading does not carry it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorInput {
    pub omega_ip_p: Vector3<f64>,
    pub f_p: Vector3<f64>,
    /// `ω̇_IP^P` (rad/s²).
    pub omega_dot_ip_p: Vector3<f64>,
}

impl SensorInput {
    /// Rates and specific force with no angular acceleration.
    pub fn new(omega_ip_p: Vector3<f64>, f_p: Vector3<f64>) -> Self {
        Self {
            omega_ip_p,
            f_p,
            omega_dot_ip_p: Vector3::zeros(),
        }
    }

    /// The input moved by `d` along coordinate `k` of `(ω, f, ω̇)` (0–8), for central
    /// differences over the inputs.
    pub fn moved(&self, k: usize, d: f64) -> Self {
        let mut v = *self;
        match k {
            0..=2 => v.omega_ip_p[k] += d,
            3..=5 => v.f_p[k - 3] += d,
            _ => v.omega_dot_ip_p[k - 6] += d,
        }
        v
    }

    /// The input the given triad reads.
    pub fn of(&self, triad: Triad) -> &Vector3<f64> {
        match triad {
            Triad::Gyro => &self.omega_ip_p,
            Triad::Accel => &self.f_p,
        }
    }
}

/// The most states one term may have (a 3 × 3 matrix's nine).
pub const MAX_TERM_DIM: usize = 9;

/// One instrument error term: a block of random-constant states (three unless
/// [`ErrorTerm::suffixes`] says otherwise, at most [`MAX_TERM_DIM`]).
pub trait ErrorTerm: Debug + Send + Sync {
    /// The triad whose reading this term corrupts.
    fn triad(&self) -> Triad;
    /// The kind of error, e.g. `bias`; the block is named `<triad>_<kind>`.
    fn kind(&self) -> &'static str;
    /// Unit of its states (SI).
    fn unit(&self) -> &'static str;
    /// The suffix of each state's name, one per state: `x, y, z` unless said (a matrix
    /// term's `xx, yx, ...`; `""` names a one-state term by its block alone).
    fn suffixes(&self) -> &'static [&'static str] {
        &AXES
    }
    /// Number of states.
    fn dim(&self) -> usize {
        self.suffixes().len()
    }
    /// `∂δ/∂θ` column by column: `out[k] = ∂δ/∂θ_k`, `out.len() == dim()`.
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]);
    /// [`ErrorTerm::jacobian_into`] into the first `dim()` entries of a stack buffer, which it
    /// returns.
    fn columns<'b>(
        &self,
        input: &SensorInput,
        buf: &'b mut [Vector3<f64>; MAX_TERM_DIM],
    ) -> &'b [Vector3<f64>] {
        let cols = &mut buf[..self.dim()];
        self.jacobian_into(input, cols);
        cols
    }
    /// The reading error it makes, `S(u) θ` with `theta` its own states: the columns summed
    /// (a term whose sensitivity costs more than its error may write the error directly; the
    /// compensation of every sample evaluates the terms not affine in their input).
    fn reading_error(&self, input: &SensorInput, theta: &[f64]) -> Vector3<f64> {
        if self.dim() == 3 {
            return self.sensitivity(input) * Vector3::new(theta[0], theta[1], theta[2]);
        }
        let mut buf = [Vector3::zeros(); MAX_TERM_DIM];
        self.columns(input, &mut buf)
            .iter()
            .zip(theta)
            .map(|(c, th)| c * *th)
            .sum()
    }
    /// `∂δ/∂θ` of a three-state term as one matrix (a term may override it with fewer
    /// operations). Panics for a term of another size: callers branch on [`ErrorTerm::dim`].
    fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64> {
        assert_eq!(self.dim(), 3, "sensitivity of a {}-state term", self.dim());
        let mut c = [Vector3::zeros(); 3];
        self.jacobian_into(input, &mut c);
        Matrix3::from_columns(&c)
    }
    /// Whether its sensitivity reads the angular acceleration `ω̇` (an estimator from recorded
    /// readings then differentiates the gyro rate).
    fn reads_angular_acceleration(&self) -> bool {
        false
    }
    /// The unit its `k`-th state is shown in (tables, report, summary.json); the SI unit's
    /// field unit by default ([`display_unit_of`]).
    fn display_unit(&self, _k: usize) -> DisplayUnit {
        display_unit_of(self.unit())
    }
    /// The prior of its states: the `[prior]` key, its doc, default 1σ and range.
    fn prior(&self) -> PriorDecl;
    /// The block name, `<triad>_<kind>`.
    fn block_name(&self) -> String {
        format!("{}_{}", self.triad().prefix(), self.kind())
    }
    /// `acc += g · ∂δ/∂θ` (3×3, three-state terms): what the design loop needs per step for
    /// a term that is not affine in its input (affine terms go through input moments
    /// instead); such a term may override it with fewer operations.
    fn add_left_product(&self, g: &Matrix3<f64>, input: &SensorInput, acc: &mut Matrix3<f64>) {
        *acc += g * self.sensitivity(input);
    }
    /// `acc += Σ_j g_j · ∂δ/∂θ(input_j)`; each implementation gets its own copy of this loop,
    /// so its `add_left_product` is inlined.
    fn add_left_products(
        &self,
        g: &[Matrix3<f64>],
        inputs: &[SensorInput],
        acc: &mut Matrix3<f64>,
    ) {
        for (gj, uj) in g.iter().zip(inputs) {
            self.add_left_product(gj, uj, acc);
        }
    }
    /// Whether `∂δ/∂θ` is affine in the term's own triad's input alone,
    /// `S(u) = S₀ + Σ_b u_b S_b` with u what [`ErrorTerm::triad`] reads (true of the thesis's
    /// four kinds). A term that is not (a K2 nonlinearity, a gyro g-sensitivity reading f^P)
    /// must keep the default `false`. It lets a design loop sum input moments over many steps
    /// instead of forming `g · S(u)` per step, and the estimator compensate a reading by one
    /// linear solve.
    fn is_affine_in_input(&self) -> bool {
        false
    }
    /// `[S₀, S_x, S_y, S_z]` of an affine term (see [`ErrorTerm::is_affine_in_input`]), read
    /// off `sensitivity` at u = 0 and at the unit vectors; `None` if the term is not affine.
    fn affine_sensitivity(&self) -> Option<[Matrix3<f64>; 4]> {
        if !self.is_affine_in_input() || self.dim() != 3 {
            return None;
        }
        let at = |u: Vector3<f64>| self.sensitivity(&SensorInput::new(u, u));
        let s0 = at(Vector3::zeros());
        Some([
            s0,
            at(Vector3::x()) - s0,
            at(Vector3::y()) - s0,
            at(Vector3::z()) - s0,
        ])
    }
    /// `acc += (∂δ/∂θ)ᵀ μ` (three-state terms): what a covector sweep needs per term.
    fn add_transpose_product(
        &self,
        mu: &Vector3<f64>,
        input: &SensorInput,
        acc: &mut Vector3<f64>,
    ) {
        *acc += self.sensitivity(input).tr_mul(mu);
    }
    /// `∂δ/∂(ω, f)` of this term's reading error `δ = S(u) θ` at the input `u`, for its states'
    /// values `theta` (`theta.len() == dim()`): 3 × 6, the columns ω then f (ω̇ held fixed).
    /// What the estimator's compensated-input map needs for a term that is not affine in its
    /// input. The default is the central difference over ±1e-3 (1 + |u_k|), exact for a term of
    /// at most second degree in ω and f (all of this crate's); a term may give it in closed
    /// form (checked against the default by `closed_form_input_jacobians_match_the_difference`).
    fn input_jacobian(&self, input: &SensorInput, theta: &[f64]) -> Matrix3x6<f64> {
        let error = |v: &SensorInput| -> Vector3<f64> {
            let mut buf = [Vector3::zeros(); MAX_TERM_DIM];
            self.columns(v, &mut buf)
                .iter()
                .zip(theta)
                .map(|(c, th)| c * *th)
                .sum()
        };
        let mut j = Matrix3x6::zeros();
        for k in 0..6 {
            let x = if k < 3 {
                input.omega_ip_p[k]
            } else {
                input.f_p[k - 3]
            };
            let h = 1e-3 * (1.0 + x.abs());
            j.set_column(
                k,
                &((error(&input.moved(k, h)) - error(&input.moved(k, -h))) / (2.0 * h)),
            );
        }
        j
    }
    /// `out[k] += (∂δ/∂θ_k) · μ` for a term of any size (`out.len() == dim()`).
    fn add_transpose_product_into(&self, mu: &Vector3<f64>, input: &SensorInput, out: &mut [f64]) {
        let mut buf = [Vector3::zeros(); MAX_TERM_DIM];
        for (o, c) in out.iter_mut().zip(self.columns(input, &mut buf)) {
            *o += c.dot(mu);
        }
    }
}

/// `out[k] = column k of m`: a three-state term's [`ErrorTerm::jacobian_into`] from its
/// [`ErrorTerm::sensitivity`].
pub fn columns_into(m: &Matrix3<f64>, out: &mut [Vector3<f64>]) {
    for (k, o) in out.iter_mut().enumerate() {
        *o = m.column(k).into_owned();
    }
}

/// The prior of a block's states as a scenario declares it: the key of `[prior]`, its doc
/// (with the unit), the default 1σ and the allowed range of each state's 1σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorDecl {
    pub key: &'static str,
    pub doc: &'static str,
    pub default: f64,
    pub min: f64,
    pub max: f64,
}

/// An instrument term placed in the state vector with its prior 1σ.
#[derive(Debug)]
pub struct InstrumentBlock {
    pub term: Box<dyn ErrorTerm>,
    /// Indices of its states in the full vector.
    pub range: Range<usize>,
    /// Prior 1σ of each of its states.
    pub prior_sigma: Vec<f64>,
}

/// The prior 1σ of the navigation blocks, per axis: position and velocity in E, attitude in
/// E or in the axes `attitude_axes_e` (e.g. the site's NED, as a rate-table tool gives
/// 0.1°, 0.1°, 1° for level and heading).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavPrior {
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    pub attitude_rad: [f64; 3],
    /// The axes (columns, in E) along which `attitude_rad` are independent; `None`: E's own,
    /// so the prior is diagonal.
    pub attitude_axes_e: Option<Matrix3<f64>>,
}

impl NavPrior {
    /// Thesis appendix B: 10 m, 0.1 m/s, 1 mrad.
    pub const THESIS: NavPrior = NavPrior {
        position_m: [10.0; 3],
        velocity_m_s: [0.1; 3],
        attitude_rad: [1e-3; 3],
        attitude_axes_e: None,
    };

    /// The declarations of the three navigation blocks' priors, in layout order.
    pub const DECLS: [PriorDecl; 3] = [
        PriorDecl {
            key: "position_m",
            doc: "initial 1σ of position (m)",
            default: 10.0,
            min: 1e-6,
            max: 1000.0,
        },
        PriorDecl {
            key: "velocity_m_s",
            doc: "initial 1σ of velocity (m/s)",
            default: 0.1,
            min: 1e-6,
            max: 100.0,
        },
        PriorDecl {
            key: "attitude_rad",
            doc: "initial 1σ of attitude (rad)",
            default: 1e-3,
            min: 1e-9,
            max: 1.0,
        },
    ];
}

/// A model that cannot be composed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Two terms with the same block name (they would share its states).
    #[error("the error model lists the block `{0}` twice")]
    DuplicateBlock(String),
    /// A prior with another number of 1σ than the term has states.
    #[error("the block `{block}` has {dim} states but its prior gives {given} 1σ")]
    PriorLength {
        block: String,
        dim: usize,
        given: usize,
    },
    /// A term with no states or more than [`MAX_TERM_DIM`].
    #[error("the block `{block}` has {dim} states; allowed: 1 to {MAX_TERM_DIM}")]
    TermSize { block: String, dim: usize },
}

/// The error model: the state layout, the instrument terms and every block's prior 1σ.
#[derive(Debug)]
pub struct ErrorModel {
    layout: StateLayout,
    terms: Vec<InstrumentBlock>,
    nav_prior: NavPrior,
}

impl ErrorModel {
    /// A model of the given terms (in order), each with the prior 1σ of its states.
    pub fn new(
        nav_prior: NavPrior,
        terms: Vec<(Box<dyn ErrorTerm>, Vec<f64>)>,
    ) -> Result<Self, ModelError> {
        let names: Vec<String> = terms.iter().map(|(t, _)| t.block_name()).collect();
        for (i, ((t, prior), name)) in terms.iter().zip(&names).enumerate() {
            if names[..i].contains(name) {
                return Err(ModelError::DuplicateBlock(name.clone()));
            }
            if t.dim() == 0 || t.dim() > MAX_TERM_DIM {
                return Err(ModelError::TermSize {
                    block: name.clone(),
                    dim: t.dim(),
                });
            }
            if prior.len() != t.dim() {
                return Err(ModelError::PriorLength {
                    block: name.clone(),
                    dim: t.dim(),
                    given: prior.len(),
                });
            }
        }
        let layout = StateLayout::new(terms.iter().zip(&names).map(|((t, _), n)| BlockDecl {
            name: n.as_str(),
            unit: t.unit(),
            suffixes: t.suffixes(),
        }));
        let terms = terms
            .into_iter()
            .zip(
                layout
                    .instrument_blocks()
                    .map(|b| b.range.clone())
                    .collect::<Vec<_>>(),
            )
            .map(|((term, prior_sigma), range)| InstrumentBlock {
                term,
                range,
                prior_sigma,
            })
            .collect();
        Ok(Self {
            layout,
            terms,
            nav_prior,
        })
    }

    /// The thesis's 33-state model with the thesis's priors ([`THESIS_TERMS`], appendix B).
    pub fn thesis() -> Self {
        let terms = THESIS_TERMS
            .iter()
            .map(|name| {
                let t = term(name).expect("a catalogued term");
                let d = t.prior().default;
                (t, vec![d; 3])
            })
            .collect();
        Self::new(NavPrior::THESIS, terms).expect("distinct blocks")
    }

    pub fn layout(&self) -> &StateLayout {
        &self.layout
    }

    pub fn terms(&self) -> &[InstrumentBlock] {
        &self.terms
    }

    pub fn nav_prior(&self) -> NavPrior {
        self.nav_prior
    }

    /// Prior 1σ of every state, in layout order (the square roots of the diagonal of
    /// [`ErrorModel::prior_covariance`]).
    pub fn prior_sigma(&self) -> DVector<f64> {
        let mut s = self.declared_sigma();
        if let Some(att) = self.attitude_prior() {
            for k in 0..3 {
                s[nav::ATTITUDE_ROW + k] = att[(k, k)].sqrt();
            }
        }
        s
    }

    /// The prior covariance P₀: diagonal, except the attitude block where the attitude prior
    /// is given in other axes than E (`C diag(σ²) Cᵀ`).
    pub fn prior_covariance(&self) -> DMatrix<f64> {
        let mut p = DMatrix::from_diagonal(&self.declared_sigma().map(|s| s * s));
        if let Some(att) = self.attitude_prior() {
            p.fixed_view_mut::<3, 3>(nav::ATTITUDE_ROW, nav::ATTITUDE_ROW)
                .copy_from(&att);
        }
        p
    }

    /// `L` with `L Lᵀ` the attitude block of P₀ (`C diag(σ)`, or `diag(σ)`): how a draw from
    /// the prior turns three standard normals into an attitude error.
    pub fn attitude_prior_factor(&self) -> Matrix3<f64> {
        let d = Matrix3::from_diagonal(&Vector3::from(self.nav_prior.attitude_rad));
        self.nav_prior.attitude_axes_e.map_or(d, |c| c * d)
    }

    /// The attitude block of P₀ where it is not diagonal.
    fn attitude_prior(&self) -> Option<Matrix3<f64>> {
        let l = self.attitude_prior_factor();
        self.nav_prior.attitude_axes_e.map(|_| l * l.transpose())
    }

    /// The 1σ as declared (the attitude's along its own axes).
    fn declared_sigma(&self) -> DVector<f64> {
        let mut s = DVector::zeros(self.layout.dim());
        let np = self.nav_prior;
        for (r, v) in [
            (nav::POSITION, np.position_m),
            (nav::VELOCITY, np.velocity_m_s),
            (nav::ATTITUDE, np.attitude_rad),
        ] {
            s.rows_mut(r.start, r.len()).copy_from_slice(&v);
        }
        for t in &self.terms {
            s.rows_mut(t.range.start, t.range.len())
                .copy_from_slice(&t.prior_sigma);
        }
        s
    }

    /// Whether a term reads the angular acceleration ([`ErrorTerm::reads_angular_acceleration`]).
    pub fn reads_angular_acceleration(&self) -> bool {
        self.terms
            .iter()
            .any(|t| t.term.reads_angular_acceleration())
    }

    /// The display unit of state `i` (navigation blocks: m, m/s, arcsec).
    pub fn display_unit(&self, i: usize) -> DisplayUnit {
        match self.terms.iter().find(|t| t.range.contains(&i)) {
            Some(t) => t.term.display_unit(i - t.range.start),
            None => {
                let (_, unit) = self.layout.state(i).expect("index in layout");
                display_unit_of(unit)
            }
        }
    }

    /// The error of a triad's reading for true inputs `input` and instrument-error values
    /// `theta` (full state vector; only the instrument part is read): `δ = Σ S_j(u) θ_j`.
    pub fn reading_error(
        &self,
        triad: Triad,
        input: &SensorInput,
        theta: &DVector<f64>,
    ) -> Vector3<f64> {
        (0..self.terms.len())
            .filter(|k| self.terms[*k].term.triad() == triad)
            .map(|k| self.term_reading_error(k, input, theta))
            .sum()
    }

    /// `∂δ_k/∂(ω, f)` of term `k`'s reading error at `input` for the instrument values in
    /// `theta` (full state vector): [`ErrorTerm::input_jacobian`].
    pub fn term_input_jacobian(
        &self,
        k: usize,
        input: &SensorInput,
        theta: &DVector<f64>,
    ) -> Matrix3x6<f64> {
        let t = &self.terms[k];
        t.term
            .input_jacobian(input, &theta.as_slice()[t.range.clone()])
    }

    /// The part of its triad's reading error that term `k` (of [`ErrorModel::terms`]) makes:
    /// `S_k(u) θ_k`.
    pub fn term_reading_error(
        &self,
        k: usize,
        input: &SensorInput,
        theta: &DVector<f64>,
    ) -> Vector3<f64> {
        let t = &self.terms[k];
        t.term
            .reading_error(input, &theta.as_slice()[t.range.clone()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_decomposition_reproduces_every_sensitivity() {
        // A term declared affine must satisfy S(u) = S₀ + Σ u_b S_b at any input.
        let terms: Vec<Box<dyn ErrorTerm>> = vec![
            Box::new(Bias(Triad::Gyro)),
            Box::new(ScaleFactor(Triad::Accel)),
            Box::new(Misalignment(Triad::Gyro)),
            Box::new(NonOrthogonality(Triad::Accel)),
        ];
        let u = Vector3::new(0.7, -2.3, 9.1);
        let input = SensorInput::new(u, u);
        for t in &terms {
            let [s0, sx, sy, sz] = t.affine_sensitivity().expect("declared affine");
            let rebuilt = s0 + sx * u.x + sy * u.y + sz * u.z;
            assert!(
                (rebuilt - t.sensitivity(&input)).norm() < 1e-14,
                "{}",
                t.kind()
            );
        }
    }

    /// Every term's reading error is its sensitivity's columns times its states (the terms
    /// that write the error directly agree with their Jacobian), to 1e-15 of the largest
    /// column, at inputs with ω̇.
    #[test]
    fn prop_reading_error_is_the_columns_times_the_states() {
        for term in super::terms::catalogue() {
            for k in 0..20 {
                let x = k as f64;
                let mut input = SensorInput::new(
                    Vector3::new((0.3 * x).sin(), (0.7 * x).cos(), 0.2 * x - 1.0),
                    Vector3::new(2.0 * (1.1 * x).cos(), -9.8 + 0.1 * x, (0.5 * x).sin()),
                );
                input.omega_dot_ip_p = Vector3::new(0.1 * x, -(0.4 * x).sin(), 0.3);
                let theta: Vec<f64> = (0..term.dim())
                    .map(|i| 1e-3 * (i as f64 + 1.0 - x))
                    .collect();
                let mut buf = [Vector3::zeros(); MAX_TERM_DIM];
                let cols = term.columns(&input, &mut buf);
                let want: Vector3<f64> = cols.iter().zip(&theta).map(|(c, t)| c * *t).sum();
                let scale = cols.iter().map(|c| c.norm()).fold(1.0, f64::max) * 1e-3 * 25.0;
                let got = term.reading_error(&input, &theta);
                assert!(
                    (got - want).norm() <= 1e-15 * scale,
                    "{:?} {k}: {got} vs {want}",
                    term.kind()
                );
            }
        }
    }

    #[test]
    fn xval_reading_error_is_b_plus_e_u() {
        // δ = b + (diag(s) + [m×] + ñ) u, written out by hand for one reading.
        let model = ErrorModel::new(
            NavPrior {
                position_m: [1.0; 3],
                velocity_m_s: [1.0; 3],
                attitude_rad: [1.0; 3],
                attitude_axes_e: None,
            },
            vec![
                (Box::new(Misalignment(Triad::Accel)), vec![1.0; 3]),
                (Box::new(ScaleFactor(Triad::Accel)), vec![1.0; 3]),
                (Box::new(Bias(Triad::Accel)), vec![1.0; 3]),
                (Box::new(NonOrthogonality(Triad::Accel)), vec![1.0; 3]),
            ],
        )
        .unwrap();
        let u = Vector3::new(1.0, -2.0, 9.0);
        let (m, s, b, n) = (
            Vector3::new(1e-3, 2e-3, -3e-3),
            Vector3::new(4e-3, 5e-3, 6e-3),
            Vector3::new(0.1, 0.2, 0.3),
            Vector3::new(-7e-3, 8e-3, 9e-3),
        );
        let mut theta = DVector::zeros(model.layout().dim());
        theta.fixed_rows_mut::<3>(9).copy_from(&m);
        theta.fixed_rows_mut::<3>(12).copy_from(&s);
        theta.fixed_rows_mut::<3>(15).copy_from(&b);
        theta.fixed_rows_mut::<3>(18).copy_from(&n);
        let e = Matrix3::new(
            s.x,
            -m.z + n.z,
            m.y + n.y, //
            m.z + n.z,
            s.y,
            -m.x + n.x, //
            -m.y + n.y,
            m.x + n.x,
            s.z,
        );
        // Misalignment enters as −[u×] m = m × u = [m×] u.
        let expected = b + e * u;
        let input = SensorInput::new(Vector3::zeros(), u);
        let got = model.reading_error(Triad::Accel, &input, &theta);
        assert!((got - expected).norm() < 1e-15, "{got} vs {expected}");
        assert_eq!(
            model.reading_error(Triad::Gyro, &input, &theta),
            Vector3::zeros()
        );
    }
}

/// Which axes define the platform frame P.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PlatformFrame {
    /// An abstract platform frame; both triads are misaligned from it (the thesis, 33 states).
    #[default]
    Platform,
    /// P is the accelerometer triad's frame: no accelerometer misalignment states (30), so a
    /// common rotation of both triads is part of the attitude error, as in calibration tools
    /// that define the body frame by the accelerometers.
    Accelerometer,
}

impl PlatformFrame {
    pub fn as_str(self) -> &'static str {
        match self {
            PlatformFrame::Platform => "platform",
            PlatformFrame::Accelerometer => "accelerometer",
        }
    }
}
