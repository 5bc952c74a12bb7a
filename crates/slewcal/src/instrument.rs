//! Instrument error terms: the gyro and accelerometer error model (MODEL.md "Error state",
//! thesis §2.3 and eq. 2.15–2.17).
//!
//! A triad reading input `u` (ω_IP^P for gyros, f^P for accelerometers) is in error by
//! `δ = b + E(s, m, n) u`, `E = diag(s) + [m×] + ñ`, so the sensitivities are
//! `∂δ/∂s = û`, `∂δ/∂m = −[u×]`, `∂δ/∂b = I`, `∂δ/∂n = ũ`. Each term is one type implementing
//! [`ErrorTerm`]; a model is an ordered list of terms with their prior 1σ. A new term (say an
//! accelerometer K2 nonlinearity with sensitivity `diag(u²)`, or gyro g-sensitivity reading
//! `f^P` as its input) is one new type and one line in the model — the layout, F, Φ and the
//! filter follow from it.

use crate::notation::{hat, skew, tilde};
use crate::state::StateLayout;
use nalgebra::{DVector, Matrix3, Vector3};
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

/// The true inputs of both triads at one instant, in P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorInput {
    pub omega_ip_p: Vector3<f64>,
    pub f_p: Vector3<f64>,
}

impl SensorInput {
    /// The input the given triad reads.
    pub fn of(&self, triad: Triad) -> &Vector3<f64> {
        match triad {
            Triad::Gyro => &self.omega_ip_p,
            Triad::Accel => &self.f_p,
        }
    }
}

/// One three-state instrument error term, a random constant.
pub trait ErrorTerm: Debug + Send + Sync {
    /// The triad whose reading this term corrupts.
    fn triad(&self) -> Triad;
    /// The kind of error, e.g. `bias`; the block is named `<triad>_<kind>`.
    fn kind(&self) -> &'static str;
    /// Unit of the three states.
    fn unit(&self) -> &'static str;
    /// `∂δ/∂θ`: how the triad's reading error changes with this term's three states.
    fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64>;
    /// The block name, `<triad>_<kind>`.
    fn block_name(&self) -> String {
        format!("{}_{}", self.triad().prefix(), self.kind())
    }
    /// `acc += g · ∂δ/∂θ` (3×3): what the design loop needs per step for a term that is not
    /// affine in its input (affine terms go through input moments instead); such a term may
    /// override it with fewer operations.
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
        if !self.is_affine_in_input() {
            return None;
        }
        let at = |u: Vector3<f64>| {
            let input = SensorInput {
                omega_ip_p: u,
                f_p: u,
            };
            self.sensitivity(&input)
        };
        let s0 = at(Vector3::zeros());
        Some([
            s0,
            at(Vector3::x()) - s0,
            at(Vector3::y()) - s0,
            at(Vector3::z()) - s0,
        ])
    }
    /// `acc += (∂δ/∂θ)ᵀ μ`: what a covector sweep needs per term.
    fn add_transpose_product(
        &self,
        mu: &Vector3<f64>,
        input: &SensorInput,
        acc: &mut Vector3<f64>,
    ) {
        *acc += self.sensitivity(input).tr_mul(mu);
    }
}

/// Additive bias, `∂δ/∂b = I`.
#[derive(Debug, Clone, Copy)]
pub struct Bias(pub Triad);
/// Scale factor, `∂δ/∂s = û`.
#[derive(Debug, Clone, Copy)]
pub struct ScaleFactor(pub Triad);
/// Misalignment (a small rotation of the triad), `∂δ/∂m = −[u×]`.
#[derive(Debug, Clone, Copy)]
pub struct Misalignment(pub Triad);
/// Non-orthogonality (symmetric skew of the input axes), `∂δ/∂n = ũ`.
#[derive(Debug, Clone, Copy)]
pub struct NonOrthogonality(pub Triad);

impl ErrorTerm for Bias {
    fn triad(&self) -> Triad {
        self.0
    }
    fn is_affine_in_input(&self) -> bool {
        true
    }
    fn kind(&self) -> &'static str {
        "bias"
    }
    fn unit(&self) -> &'static str {
        match self.0 {
            Triad::Gyro => "rad/s",
            Triad::Accel => "m/s^2",
        }
    }
    fn sensitivity(&self, _input: &SensorInput) -> Matrix3<f64> {
        Matrix3::identity()
    }
    fn add_transpose_product(
        &self,
        mu: &Vector3<f64>,
        _input: &SensorInput,
        acc: &mut Vector3<f64>,
    ) {
        *acc += mu;
    }
}

impl ErrorTerm for ScaleFactor {
    fn triad(&self) -> Triad {
        self.0
    }
    fn is_affine_in_input(&self) -> bool {
        true
    }
    fn kind(&self) -> &'static str {
        "scale_factor"
    }
    fn unit(&self) -> &'static str {
        "1"
    }
    fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64> {
        hat(input.of(self.0))
    }
    fn add_transpose_product(
        &self,
        mu: &Vector3<f64>,
        input: &SensorInput,
        acc: &mut Vector3<f64>,
    ) {
        *acc += input.of(self.0).component_mul(mu);
    }
}

impl ErrorTerm for Misalignment {
    fn triad(&self) -> Triad {
        self.0
    }
    fn is_affine_in_input(&self) -> bool {
        true
    }
    fn kind(&self) -> &'static str {
        "misalignment"
    }
    fn unit(&self) -> &'static str {
        "rad"
    }
    fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64> {
        -skew(input.of(self.0))
    }
    fn add_transpose_product(
        &self,
        mu: &Vector3<f64>,
        input: &SensorInput,
        acc: &mut Vector3<f64>,
    ) {
        // (−[u×])ᵀ μ = [u×] μ = u × μ.
        *acc += input.of(self.0).cross(mu);
    }
}

impl ErrorTerm for NonOrthogonality {
    fn triad(&self) -> Triad {
        self.0
    }
    fn is_affine_in_input(&self) -> bool {
        true
    }
    fn kind(&self) -> &'static str {
        "nonorthogonality"
    }
    fn unit(&self) -> &'static str {
        "rad"
    }
    fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64> {
        tilde(input.of(self.0))
    }
}

/// An instrument term placed in the state vector with its prior 1σ.
#[derive(Debug)]
pub struct InstrumentBlock {
    pub term: Box<dyn ErrorTerm>,
    /// Indices of its three states in the full vector.
    pub range: Range<usize>,
    /// Prior 1σ of each of its states (the thesis's appendix B value).
    pub prior_sigma: f64,
}

/// The prior 1σ of the navigation blocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavPrior {
    pub position_m: f64,
    pub velocity_m_s: f64,
    pub attitude_rad: f64,
}

/// The error model: the state layout, the instrument terms and every block's prior 1σ.
#[derive(Debug)]
pub struct ErrorModel {
    layout: StateLayout,
    terms: Vec<InstrumentBlock>,
    nav_prior: NavPrior,
}

impl ErrorModel {
    /// A model of the given terms (in order), each with its prior 1σ.
    pub fn new(nav_prior: NavPrior, terms: Vec<(Box<dyn ErrorTerm>, f64)>) -> Self {
        let names: Vec<(String, &'static str)> = terms
            .iter()
            .map(|(t, _)| (t.block_name(), t.unit()))
            .collect();
        let layout = StateLayout::new(names.iter().map(|(n, u)| (n.as_str(), *u)));
        let terms = terms
            .into_iter()
            .map(|(term, prior_sigma)| {
                let range = layout
                    .block(&term.block_name())
                    .expect("just built")
                    .range
                    .clone();
                InstrumentBlock {
                    term,
                    range,
                    prior_sigma,
                }
            })
            .collect();
        Self {
            layout,
            terms,
            nav_prior,
        }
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

    /// Prior 1σ of every state, in layout order.
    pub fn prior_sigma(&self) -> DVector<f64> {
        let mut s = DVector::zeros(self.layout.dim());
        let np = self.nav_prior;
        for (r, v) in [
            (crate::state::nav::POSITION, np.position_m),
            (crate::state::nav::VELOCITY, np.velocity_m_s),
            (crate::state::nav::ATTITUDE, np.attitude_rad),
        ] {
            s.rows_mut(r.start, r.len()).fill(v);
        }
        for t in &self.terms {
            s.rows_mut(t.range.start, 3).fill(t.prior_sigma);
        }
        s
    }

    /// The error of a triad's reading for true inputs `input` and instrument-error values
    /// `theta` (full state vector; only the instrument part is read): `δ = Σ S_j(u) θ_j`.
    pub fn reading_error(
        &self,
        triad: Triad,
        input: &SensorInput,
        theta: &DVector<f64>,
    ) -> Vector3<f64> {
        let mut d = Vector3::zeros();
        for t in self.terms.iter().filter(|t| t.term.triad() == triad) {
            let th = theta.fixed_rows::<3>(t.range.start);
            d += t.term.sensitivity(input) * th;
        }
        d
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
        let input = SensorInput {
            omega_ip_p: u,
            f_p: u,
        };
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

    #[test]
    fn xval_reading_error_is_b_plus_e_u() {
        // δ = b + (diag(s) + [m×] + ñ) u, written out by hand for one reading.
        let model = ErrorModel::new(
            NavPrior {
                position_m: 1.0,
                velocity_m_s: 1.0,
                attitude_rad: 1.0,
            },
            vec![
                (Box::new(Misalignment(Triad::Accel)), 1.0),
                (Box::new(ScaleFactor(Triad::Accel)), 1.0),
                (Box::new(Bias(Triad::Accel)), 1.0),
                (Box::new(NonOrthogonality(Triad::Accel)), 1.0),
            ],
        );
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
        let input = SensorInput {
            omega_ip_p: Vector3::zeros(),
            f_p: u,
        };
        let got = model.reading_error(Triad::Accel, &input, &theta);
        assert!((got - expected).norm() < 1e-15, "{got} vs {expected}");
        assert_eq!(
            model.reading_error(Triad::Gyro, &input, &theta),
            Vector3::zeros()
        );
    }
}

/// Prior 1σ of the thesis's model (appendix B), one value per block; also the scenario's
/// `[prior]` section, so the key names carry the units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThesisPriors {
    pub position_m: f64,
    pub velocity_m_s: f64,
    pub attitude_rad: f64,
    pub gyro_misalignment_rad: f64,
    pub gyro_scale_factor: f64,
    pub gyro_bias_rad_s: f64,
    pub gyro_nonorthogonality_rad: f64,
    pub accel_misalignment_rad: f64,
    pub accel_scale_factor: f64,
    pub accel_bias_m_s2: f64,
    pub accel_nonorthogonality_rad: f64,
}

impl Default for ThesisPriors {
    /// Thesis appendix B.
    fn default() -> Self {
        Self {
            position_m: 10.0,
            velocity_m_s: 0.1,
            attitude_rad: 1e-3,
            gyro_misalignment_rad: 5e-4,
            gyro_scale_factor: 2e-4,
            gyro_bias_rad_s: 4.8e-7,
            gyro_nonorthogonality_rad: 5e-4,
            accel_misalignment_rad: 5e-5,
            accel_scale_factor: 1e-5,
            accel_bias_m_s2: 3e-4,
            accel_nonorthogonality_rad: 5e-5,
        }
    }
}

impl ThesisPriors {
    /// The navigation blocks' prior.
    pub fn nav(&self) -> NavPrior {
        NavPrior {
            position_m: self.position_m,
            velocity_m_s: self.velocity_m_s,
            attitude_rad: self.attitude_rad,
        }
    }
}

/// Which axes define the platform frame P.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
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

impl ErrorModel {
    /// The thesis's 33-state model in the thesis's order (§2.3): gyro misalignment, scale
    /// factor, bias, non-orthogonality, then the same four for the accelerometers.
    pub fn thesis(p: &ThesisPriors) -> Self {
        Self::thesis_in_frame(p, PlatformFrame::Platform)
    }

    /// The thesis's model with the platform frame defined as `frame` says: with
    /// [`PlatformFrame::Accelerometer`] the accelerometer misalignment block is left out.
    pub fn thesis_in_frame(p: &ThesisPriors, frame: PlatformFrame) -> Self {
        use Triad::{Accel, Gyro};
        let mut terms: Vec<(Box<dyn ErrorTerm>, f64)> = vec![
            (Box::new(Misalignment(Gyro)), p.gyro_misalignment_rad),
            (Box::new(ScaleFactor(Gyro)), p.gyro_scale_factor),
            (Box::new(Bias(Gyro)), p.gyro_bias_rad_s),
            (
                Box::new(NonOrthogonality(Gyro)),
                p.gyro_nonorthogonality_rad,
            ),
        ];
        if frame == PlatformFrame::Platform {
            terms.push((Box::new(Misalignment(Accel)), p.accel_misalignment_rad));
        }
        terms.push((Box::new(ScaleFactor(Accel)), p.accel_scale_factor));
        terms.push((Box::new(Bias(Accel)), p.accel_bias_m_s2));
        terms.push((
            Box::new(NonOrthogonality(Accel)),
            p.accel_nonorthogonality_rad,
        ));
        Self::new(p.nav(), terms)
    }
}

#[cfg(test)]
mod thesis_tests {
    use super::*;

    /// The fast products of each term equal the products with its sensitivity matrix.
    #[test]
    fn specialized_products_equal_the_generic_ones() {
        let m = ErrorModel::thesis(&ThesisPriors::default());
        let input = SensorInput {
            omega_ip_p: Vector3::new(0.3, -1.1, 0.7),
            f_p: Vector3::new(-2.0, 9.0, 60.0),
        };
        let g = Matrix3::new(1.0, -2.0, 0.5, 0.3, 4.0, -1.5, 2.2, 0.1, -0.7);
        let mu = Vector3::new(0.4, -0.9, 1.3);
        for t in m.terms() {
            let s = t.term.sensitivity(&input);
            let mut acc = Matrix3::identity();
            t.term.add_left_product(&g, &input, &mut acc);
            assert!(
                (acc - Matrix3::identity() - g * s).norm() < 1e-12,
                "{}",
                t.term.block_name()
            );
            let mut v = Vector3::new(1.0, 1.0, 1.0);
            t.term.add_transpose_product(&mu, &input, &mut v);
            assert!((v - Vector3::new(1.0, 1.0, 1.0) - s.transpose() * mu).norm() < 1e-12);
        }
    }

    #[test]
    fn thesis_layout_matches_section_2_3() {
        let m = ErrorModel::thesis(&ThesisPriors::default());
        let l = m.layout();
        assert_eq!(l.dim(), 33);
        // Thesis §2.3 numbers states from 1: 10–12 gyro misalignment, ..., 31–33 accel non-orth.
        for (name, first) in [
            ("gyro_misalignment", 10),
            ("gyro_scale_factor", 13),
            ("gyro_bias", 16),
            ("gyro_nonorthogonality", 19),
            ("accel_misalignment", 22),
            ("accel_scale_factor", 25),
            ("accel_bias", 28),
            ("accel_nonorthogonality", 31),
        ] {
            assert_eq!(l.block(name).unwrap().range.start, first - 1, "{name}");
        }
        let s = m.prior_sigma();
        assert_eq!(s[0], 10.0);
        let a = ErrorModel::thesis_in_frame(&ThesisPriors::default(), PlatformFrame::Accelerometer);
        assert_eq!(a.layout().dim(), 30);
        assert!(a.layout().block("accel_misalignment").is_none());
        assert_eq!(
            a.layout().block("accel_scale_factor").unwrap().range.start,
            21
        );
        assert_eq!(s[l.index_of("gyro_bias_y").unwrap()], 4.8e-7);
        assert_eq!(s[32], 5e-5);
    }
}
