//! The thesis's four kinds of instrument error (§2.3, eq. 2.15–2.17), each for either triad:
//! bias `∂δ/∂b = I`, scale factor `∂δ/∂s = û`, misalignment `∂δ/∂m = −[u×]`,
//! non-orthogonality `∂δ/∂n = ũ` — all affine in the triad's input — with their priors
//! (thesis appendix B), and the [`catalogue`] of every term a scenario can list.

use super::{columns_into, ErrorTerm, PriorDecl, SensorInput, Triad};
use crate::model::notation::{hat, skew, tilde};
use nalgebra::{Matrix3, Vector3};

/// Every term kind a scenario's `model.terms` can list: the thesis's (§2.3, in its order),
/// then the rate table's (`table_terms.rs`); one line per kind.
pub fn catalogue() -> Vec<Box<dyn ErrorTerm>> {
    use super::table_terms::*;
    use Triad::{Accel, Gyro};
    vec![
        Box::new(Misalignment(Gyro)),
        Box::new(ScaleFactor(Gyro)),
        Box::new(Bias(Gyro)),
        Box::new(NonOrthogonality(Gyro)),
        Box::new(Misalignment(Accel)),
        Box::new(ScaleFactor(Accel)),
        Box::new(Bias(Accel)),
        Box::new(NonOrthogonality(Accel)),
        Box::new(GyroScaleMatrix),
        Box::new(AccelScaleMatrix),
        Box::new(AccelQuadratic),
        Box::new(AccelLeverArm),
        Box::new(GyroAccelTimeOffset),
        Box::new(GyroGSensitivity),
    ]
}

/// The term of block `name` (e.g. `gyro_bias`), if the catalogue has it.
pub fn term(name: &str) -> Option<Box<dyn ErrorTerm>> {
    catalogue().into_iter().find(|t| t.block_name() == name)
}

/// The thesis's 24 instrument states (§2.3, states 10–33), in its order.
pub const THESIS_TERMS: [&str; 8] = [
    "gyro_misalignment",
    "gyro_scale_factor",
    "gyro_bias",
    "gyro_nonorthogonality",
    "accel_misalignment",
    "accel_scale_factor",
    "accel_bias",
    "accel_nonorthogonality",
];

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
    fn prior(&self) -> PriorDecl {
        match self.0 {
            Triad::Gyro => PriorDecl {
                key: "gyro_bias_rad_s",
                doc: "initial 1σ of gyro bias (rad/s)",
                default: 4.8e-07,
                min: 1e-12,
                max: 0.1,
            },
            Triad::Accel => PriorDecl {
                key: "accel_bias_m_s2",
                doc: "initial 1σ of accelerometer bias (m/s²)",
                default: 0.0003,
                min: 1e-09,
                max: 10.0,
            },
        }
    }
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
    fn jacobian_into(&self, _input: &SensorInput, out: &mut [Vector3<f64>]) {
        columns_into(&Matrix3::identity(), out);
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
    fn prior(&self) -> PriorDecl {
        match self.0 {
            Triad::Gyro => PriorDecl {
                key: "gyro_scale_factor",
                doc: "initial 1σ of gyro scale factor (dimensionless)",
                default: 0.0002,
                min: 1e-09,
                max: 0.1,
            },
            Triad::Accel => PriorDecl {
                key: "accel_scale_factor",
                doc: "initial 1σ of accelerometer scale factor (dimensionless)",
                default: 1e-05,
                min: 1e-09,
                max: 0.1,
            },
        }
    }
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
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        columns_into(&self.sensitivity(input), out);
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
    fn prior(&self) -> PriorDecl {
        match self.0 {
            Triad::Gyro => PriorDecl {
                key: "gyro_misalignment_rad",
                doc: "initial 1σ of gyro misalignment (rad)",
                default: 0.0005,
                min: 1e-09,
                max: 0.1,
            },
            Triad::Accel => PriorDecl {
                key: "accel_misalignment_rad",
                doc: "initial 1σ of accelerometer misalignment (rad)",
                default: 5e-05,
                min: 1e-09,
                max: 0.1,
            },
        }
    }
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
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        columns_into(&self.sensitivity(input), out);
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
    fn prior(&self) -> PriorDecl {
        match self.0 {
            Triad::Gyro => PriorDecl {
                key: "gyro_nonorthogonality_rad",
                doc: "initial 1σ of gyro non-orthogonality (rad)",
                default: 0.0005,
                min: 1e-09,
                max: 0.1,
            },
            Triad::Accel => PriorDecl {
                key: "accel_nonorthogonality_rad",
                doc: "initial 1σ of accelerometer non-orthogonality (rad)",
                default: 5e-05,
                min: 1e-09,
                max: 0.1,
            },
        }
    }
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
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        columns_into(&self.sensitivity(input), out);
    }
    fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64> {
        tilde(input.of(self.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::instrument::ErrorModel;

    /// The fast products of each term equal the products with its sensitivity matrix.
    #[test]
    fn specialized_products_equal_the_generic_ones() {
        let m = ErrorModel::thesis();
        let input = SensorInput::new(Vector3::new(0.3, -1.1, 0.7), Vector3::new(-2.0, 9.0, 60.0));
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
            let mut cols = [Vector3::zeros(); 3];
            t.term.jacobian_into(&input, &mut cols);
            assert_eq!(Matrix3::from_columns(&cols), s, "{}", t.term.block_name());
        }
    }

    #[test]
    fn thesis_layout_matches_section_2_3() {
        let m = ErrorModel::thesis();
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
        assert_eq!(s[l.index_of("gyro_bias_y").unwrap()], 4.8e-7);
        assert_eq!(s[32], 5e-5);
    }

    /// Every catalogued term's block name is unique, its prior key is unique, and its default
    /// lies in its range; two terms of one block are refused.
    #[test]
    fn catalogue_is_consistent_and_duplicates_are_refused() {
        let all = catalogue();
        for (i, t) in all.iter().enumerate() {
            let p = t.prior();
            assert!(p.min <= p.default && p.default <= p.max, "{}", p.key);
            for u in &all[..i] {
                assert_ne!(u.block_name(), t.block_name());
                assert_ne!(u.prior().key, p.key);
            }
            assert_eq!(term(&t.block_name()).unwrap().block_name(), t.block_name());
        }
        let twice = vec![
            (term("gyro_bias").unwrap(), vec![1e-7; 3]),
            (term("gyro_bias").unwrap(), vec![2e-7; 3]),
        ];
        assert_eq!(
            ErrorModel::new(super::super::NavPrior::THESIS, twice).unwrap_err(),
            super::super::ModelError::DuplicateBlock("gyro_bias".into())
        );
    }
}
