//! The error terms of a rate-table systematic calibration (PSINS's `sysclbt`, Yan Gongmin's
//! toolbox), beyond the thesis's four kinds, with `u` the triad's input and `e_i` the unit
//! vector of output axis i:
//!
//! | block | states | `∂δ/∂θ_k` |
//! |---|---|---|
//! | `gyro_scale_matrix_{ij}` | 9, column-major `xx, yx, zx, xy, …` | `ω_j e_i`: δω = δK_g ω |
//! | `accel_scale_matrix_{ij}` | 6, lower triangle `xx, yx, zx, yy, zy, zz` | `f_j e_i`: δf = δK_a f |
//! | `accel_quadratic_{x,y,z}` | 3 | `f_i² e_i`: δf_i = K2_i f_i² |
//! | `accel_lever_arm_{a}_{c}` | 6, a ∈ {x, y} | `A_ac e_a`, `A = [ω̇×] + [ω×]²` |
//! | `gyro_accel_time_offset` | 1 | `ω × f`: δf = τ (ω × f) |
//! | `gyro_g_sensitivity_{ij}` | 9, column-major | `f_j e_i`: δω = G f |
//!
//! Row i of a matrix is the output axis, column j the input axis: the diagonal of δK is the
//! scale factors, the off-diagonal the misalignments. The accelerometer matrix has no upper
//! entries because the accelerometer triad defines the body frame (its x axis, and its y axis
//! within the x–y plane). The lever arms are the size effect: the x and y accelerometers sit at
//! `r_a` from the z accelerometer, the reference point, and read the tangential and centripetal
//! acceleration there, `δf_a = row_a([ω̇×] + [ω×]²) r_a`. Only the scale matrices are affine in
//! their own triad's input.

use super::{DisplayUnit, ErrorTerm, PriorDecl, SensorInput, Triad};
use crate::model::notation::skew;
use nalgebra::{Matrix3x6, Vector3};

/// The terms of PSINS's 19-position systematic calibration, in its state order (`eb, db, dKg,
/// dKa, Ka2, rx ry, tGA`).
pub const PSINS_TERMS: [&str; 7] = [
    "gyro_bias",
    "accel_bias",
    "gyro_scale_matrix",
    "accel_scale_matrix",
    "accel_quadratic",
    "accel_lever_arm",
    "gyro_accel_time_offset",
];

/// (output axis i, input axis j) of a full matrix's states, column-major.
const FULL: [(usize, usize); 9] = [
    (0, 0),
    (1, 0),
    (2, 0),
    (0, 1),
    (1, 1),
    (2, 1),
    (0, 2),
    (1, 2),
    (2, 2),
];
const FULL_SUFFIXES: [&str; 9] = ["xx", "yx", "zx", "xy", "yy", "zy", "xz", "yz", "zz"];
/// (i, j) of the lower triangle's states, column-major.
const LOWER: [(usize, usize); 6] = [(0, 0), (1, 0), (2, 0), (1, 1), (2, 1), (2, 2)];
const LOWER_SUFFIXES: [&str; 6] = ["xx", "yx", "zx", "yy", "zy", "zz"];
const LEVER_SUFFIXES: [&str; 6] = ["x_x", "x_y", "x_z", "y_x", "y_y", "y_z"];

/// `u_j e_i` for each (i, j).
fn matrix_columns(entries: &[(usize, usize)], u: &Vector3<f64>, out: &mut [Vector3<f64>]) {
    for (o, &(i, j)) in out.iter_mut().zip(entries) {
        *o = Vector3::zeros();
        o[i] = u[j];
    }
}

/// ppm on the diagonal (scale factors), arcsec off it (misalignments).
fn matrix_display(entries: &[(usize, usize)], k: usize) -> DisplayUnit {
    let (i, j) = entries[k];
    if i == j {
        DisplayUnit::PPM
    } else {
        DisplayUnit::ARCSEC
    }
}

/// The gyros' full scale-factor and misalignment matrix δK_g, `δω = δK_g ω`.
#[derive(Debug, Clone, Copy)]
pub struct GyroScaleMatrix;

impl ErrorTerm for GyroScaleMatrix {
    fn triad(&self) -> Triad {
        Triad::Gyro
    }
    fn kind(&self) -> &'static str {
        "scale_matrix"
    }
    fn unit(&self) -> &'static str {
        "1"
    }
    fn suffixes(&self) -> &'static [&'static str] {
        &FULL_SUFFIXES
    }
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        matrix_columns(&FULL, &input.omega_ip_p, out);
    }
    fn display_unit(&self, k: usize) -> DisplayUnit {
        matrix_display(&FULL, k)
    }
    fn is_affine_in_input(&self) -> bool {
        true
    }
    fn prior(&self) -> PriorDecl {
        PriorDecl {
            key: "gyro_scale_matrix",
            doc: "initial 1σ of each entry of the gyro scale matrix δK_g (dimensionless; \
                  nine values in the order xx, yx, zx, xy, yy, zy, xz, yz, zz)",
            default: 1e-4,
            min: 1e-12,
            max: 0.1,
        }
    }
}

/// The accelerometers' lower-triangular scale-factor and misalignment matrix δK_a,
/// `δf = δK_a f`.
#[derive(Debug, Clone, Copy)]
pub struct AccelScaleMatrix;

impl ErrorTerm for AccelScaleMatrix {
    fn triad(&self) -> Triad {
        Triad::Accel
    }
    fn kind(&self) -> &'static str {
        "scale_matrix"
    }
    fn unit(&self) -> &'static str {
        "1"
    }
    fn suffixes(&self) -> &'static [&'static str] {
        &LOWER_SUFFIXES
    }
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        matrix_columns(&LOWER, &input.f_p, out);
    }
    fn display_unit(&self, k: usize) -> DisplayUnit {
        matrix_display(&LOWER, k)
    }
    fn is_affine_in_input(&self) -> bool {
        true
    }
    fn prior(&self) -> PriorDecl {
        PriorDecl {
            key: "accel_scale_matrix",
            doc: "initial 1σ of each entry of the accelerometer scale matrix δK_a \
                  (dimensionless; six values in the order xx, yx, zx, yy, zy, zz)",
            default: 1e-4,
            min: 1e-12,
            max: 0.1,
        }
    }
}

/// The accelerometers' second-order scale factor K2, `δf_i = K2_i f_i²`.
#[derive(Debug, Clone, Copy)]
pub struct AccelQuadratic;

impl ErrorTerm for AccelQuadratic {
    fn triad(&self) -> Triad {
        Triad::Accel
    }
    fn kind(&self) -> &'static str {
        "quadratic"
    }
    fn unit(&self) -> &'static str {
        "s^2/m"
    }
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = Vector3::zeros();
            o[k] = input.f_p[k] * input.f_p[k];
        }
    }
    fn reading_error(&self, input: &SensorInput, theta: &[f64]) -> Vector3<f64> {
        let f = &input.f_p;
        Vector3::new(
            theta[0] * f[0] * f[0],
            theta[1] * f[1] * f[1],
            theta[2] * f[2] * f[2],
        )
    }
    /// `∂(K2_i f_i²)/∂f_i = 2 K2_i f_i`.
    fn input_jacobian(&self, input: &SensorInput, theta: &[f64]) -> Matrix3x6<f64> {
        let mut j = Matrix3x6::zeros();
        for i in 0..3 {
            j[(i, 3 + i)] = 2.0 * theta[i] * input.f_p[i];
        }
        j
    }
    fn prior(&self) -> PriorDecl {
        PriorDecl {
            key: "accel_quadratic_s2_m",
            doc: "initial 1σ of the accelerometer K2 (s²/m; 1 µg/g² = 1.0197e-7 s²/m)",
            default: 1e-5,
            min: 1e-14,
            max: 1e-1,
        }
    }
}

/// The size effect of the x and y accelerometers: their lever arms `r_x`, `r_y` from the z
/// accelerometer, `δf_a = row_a([ω̇×] + [ω×]²) r_a`.
#[derive(Debug, Clone, Copy)]
pub struct AccelLeverArm;

impl ErrorTerm for AccelLeverArm {
    fn triad(&self) -> Triad {
        Triad::Accel
    }
    fn kind(&self) -> &'static str {
        "lever_arm"
    }
    fn unit(&self) -> &'static str {
        "m"
    }
    fn suffixes(&self) -> &'static [&'static str] {
        &LEVER_SUFFIXES
    }
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        let w = skew(&input.omega_ip_p);
        let a = skew(&input.omega_dot_ip_p) + w * w;
        for (k, o) in out.iter_mut().enumerate() {
            let (row, c) = (k / 3, k % 3);
            *o = Vector3::zeros();
            o[row] = a[(row, c)];
        }
    }
    fn display_unit(&self, _k: usize) -> DisplayUnit {
        DisplayUnit::CM
    }
    fn reads_angular_acceleration(&self) -> bool {
        true
    }
    /// `δ_a = e_aᵀ(ω̇ × r_a + ω (ω·r_a) − r_a |ω|²)` for a = x, y (`[ω×]² r = ω (ω·r) − r |ω|²`).
    fn reading_error(&self, input: &SensorInput, theta: &[f64]) -> Vector3<f64> {
        let (w, w_dot) = (&input.omega_ip_p, &input.omega_dot_ip_p);
        let w2 = w.norm_squared();
        let row = |a: usize| {
            let r = Vector3::new(theta[3 * a], theta[3 * a + 1], theta[3 * a + 2]);
            w_dot.cross(&r)[a] + w[a] * w.dot(&r) - r[a] * w2
        };
        Vector3::new(row(0), row(1), 0.0)
    }
    /// Of `δ_i = e_iᵀ([ω̇×] + [ω×]²) r_i` (ω̇ held): `[ω×]² r = ω (ω·r) − r |ω|²`, so
    /// `∂/∂ω = e_iᵀ((ω·r) I + ω rᵀ − 2 r ωᵀ)`; nothing in f.
    fn input_jacobian(&self, input: &SensorInput, theta: &[f64]) -> Matrix3x6<f64> {
        let w = &input.omega_ip_p;
        let mut j = Matrix3x6::zeros();
        for row in 0..2 {
            let r = Vector3::new(theta[3 * row], theta[3 * row + 1], theta[3 * row + 2]);
            let d = w.dot(&r) * nalgebra::Matrix3::identity() + w * r.transpose()
                - 2.0 * r * w.transpose();
            for c in 0..3 {
                j[(row, c)] = d[(row, c)];
            }
        }
        j
    }
    fn prior(&self) -> PriorDecl {
        PriorDecl {
            key: "accel_lever_arm_m",
            doc: "initial 1σ of each component of the x and y accelerometers' lever arms (m; \
                  six values in the order x_x, x_y, x_z, y_x, y_y, y_z)",
            default: 0.1,
            min: 1e-9,
            max: 10.0,
        }
    }
}

/// The time offset τ of the accelerometer samples from the gyro samples, `δf = τ (ω × f)`.
#[derive(Debug, Clone, Copy)]
pub struct GyroAccelTimeOffset;

impl ErrorTerm for GyroAccelTimeOffset {
    fn triad(&self) -> Triad {
        Triad::Accel
    }
    fn kind(&self) -> &'static str {
        "time_offset"
    }
    fn block_name(&self) -> String {
        "gyro_accel_time_offset".into()
    }
    fn unit(&self) -> &'static str {
        "s"
    }
    fn suffixes(&self) -> &'static [&'static str] {
        &[""]
    }
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        out[0] = input.omega_ip_p.cross(&input.f_p);
    }
    fn reading_error(&self, input: &SensorInput, theta: &[f64]) -> Vector3<f64> {
        input.omega_ip_p.cross(&input.f_p) * theta[0]
    }
    /// Of `δ = τ ω × f`: `∂/∂ω = −τ [f×]`, `∂/∂f = τ [ω×]`.
    fn input_jacobian(&self, input: &SensorInput, theta: &[f64]) -> Matrix3x6<f64> {
        let mut j = Matrix3x6::zeros();
        j.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(-theta[0] * skew(&input.f_p)));
        j.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(theta[0] * skew(&input.omega_ip_p)));
        j
    }
    fn prior(&self) -> PriorDecl {
        PriorDecl {
            key: "gyro_accel_time_offset_s",
            doc: "initial 1σ of the accelerometer–gyro time offset (s)",
            default: 0.01,
            min: 1e-9,
            max: 1.0,
        }
    }
}

/// The gyros' g-sensitivity, a full matrix G (rad/s per m/s²), `δω = G f`.
#[derive(Debug, Clone, Copy)]
pub struct GyroGSensitivity;

impl ErrorTerm for GyroGSensitivity {
    fn triad(&self) -> Triad {
        Triad::Gyro
    }
    fn kind(&self) -> &'static str {
        "g_sensitivity"
    }
    fn unit(&self) -> &'static str {
        "rad/s/(m/s^2)"
    }
    fn suffixes(&self) -> &'static [&'static str] {
        &FULL_SUFFIXES
    }
    fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
        matrix_columns(&FULL, &input.f_p, out);
    }
    /// Of `δω = G f`: `∂/∂f = G` (its states `_ij` in column order), nothing in ω.
    fn input_jacobian(&self, _input: &SensorInput, theta: &[f64]) -> Matrix3x6<f64> {
        let mut j = Matrix3x6::zeros();
        for (k, &(i, c)) in FULL.iter().enumerate() {
            j[(i, 3 + c)] = theta[k];
        }
        j
    }
    fn prior(&self) -> PriorDecl {
        PriorDecl {
            key: "gyro_g_sensitivity_rad_s_per_m_s2",
            doc: "initial 1σ of each entry of the gyro g-sensitivity G (rad/s per m/s²; \
                  1 °/h/g = 4.944e-7; nine values in the order xx, yx, zx, xy, yy, zy, xz, yz, zz)",
            default: 5e-7,
            min: 1e-14,
            max: 1e-2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::instrument::{ErrorModel, NavPrior};
    use nalgebra::{Matrix3, Vector3};

    fn input() -> SensorInput {
        SensorInput {
            omega_ip_p: Vector3::new(0.3, -1.1, 0.7),
            f_p: Vector3::new(-2.0, 9.0, 3.5),
            omega_dot_ip_p: Vector3::new(0.05, 0.4, -0.2),
        }
    }

    /// Each term's reading error for given states, written out as the physics says it, against
    /// the model's `Σ S_k θ_k`.
    #[test]
    fn xval_reading_errors_are_the_written_out_models() {
        let u = input();
        let model = ErrorModel::new(
            NavPrior::THESIS,
            PSINS_TERMS
                .iter()
                .chain(&["gyro_g_sensitivity"])
                .map(|n| {
                    let t = super::super::term(n).unwrap();
                    let d = t.dim();
                    (t, vec![1.0; d])
                })
                .collect(),
        )
        .unwrap();
        let l = model.layout();
        assert_eq!(l.dim(), 9 + 3 + 3 + 9 + 6 + 3 + 6 + 1 + 9);
        let theta = nalgebra::DVector::from_fn(l.dim(), |i, _| 1e-3 * (1.0 + i as f64).sin());
        let get = |name: &str| theta[l.index_of(name).unwrap_or_else(|| panic!("{name}"))];
        let m = |b: &str, lower: bool| {
            Matrix3::from_fn(|i, j| {
                let n = format!("{b}_{}{}", ["x", "y", "z"][i], ["x", "y", "z"][j]);
                if lower && j > i {
                    0.0
                } else {
                    get(&n)
                }
            })
        };
        let v = |b: &str| Vector3::from_fn(|i, _| get(&format!("{b}_{}", ["x", "y", "z"][i])));
        let (w, f, wd) = (u.omega_ip_p, u.f_p, u.omega_dot_ip_p);
        let d_gyro =
            v("gyro_bias") + m("gyro_scale_matrix", false) * w + m("gyro_g_sensitivity", false) * f;
        let a = skew(&wd) + skew(&w) * skew(&w);
        let rx = v("accel_lever_arm_x");
        let ry = v("accel_lever_arm_y");
        let k2 = v("accel_quadratic");
        let d_accel = v("accel_bias")
            + m("accel_scale_matrix", true) * f
            + Vector3::new(k2.x * f.x * f.x, k2.y * f.y * f.y, k2.z * f.z * f.z)
            + Vector3::new((a * rx).x, (a * ry).y, 0.0)
            + get("gyro_accel_time_offset") * w.cross(&f);
        let got_g = model.reading_error(Triad::Gyro, &u, &theta);
        let got_a = model.reading_error(Triad::Accel, &u, &theta);
        assert!((got_g - d_gyro).norm() < 1e-15, "{got_g} vs {d_gyro}");
        assert!((got_a - d_accel).norm() < 1e-15, "{got_a} vs {d_accel}");
    }

    #[test]
    fn matrix_terms_show_ppm_on_the_diagonal_and_arcsec_off_it() {
        assert_eq!(GyroScaleMatrix.display_unit(0).name, "ppm");
        assert_eq!(GyroScaleMatrix.display_unit(1).name, "arcsec");
        assert_eq!(AccelScaleMatrix.display_unit(3).name, "ppm");
        assert_eq!(AccelScaleMatrix.display_unit(4).name, "arcsec");
        assert_eq!(AccelLeverArm.display_unit(5).name, "cm");
        assert_eq!(GyroAccelTimeOffset.display_unit(0).name, "ms");
        assert_eq!(AccelQuadratic.display_unit(0).name, "µg/g²");
    }

    /// Each closed-form `input_jacobian` against a central difference of the term's reading
    /// error written here (`Σ_k columns_k(u) θ_k` at u ± h), at a rotating, accelerating input.
    #[test]
    fn closed_form_input_jacobians_match_the_difference() {
        let u = SensorInput {
            omega_ip_p: Vector3::new(0.7, -1.3, 0.4),
            f_p: Vector3::new(-3.1, 9.7, 1.2),
            omega_dot_ip_p: Vector3::new(2.0, 0.5, -1.1),
        };
        let terms: [&dyn ErrorTerm; 4] = [
            &AccelQuadratic,
            &AccelLeverArm,
            &GyroAccelTimeOffset,
            &GyroGSensitivity,
        ];
        for t in terms {
            let theta: Vec<f64> = (0..t.dim())
                .map(|k| 0.01 * (1.0 + k as f64).sin())
                .collect();
            let error = |v: &SensorInput| -> Vector3<f64> {
                let mut buf = [Vector3::zeros(); super::super::MAX_TERM_DIM];
                t.columns(v, &mut buf)
                    .iter()
                    .zip(&theta)
                    .map(|(c, th)| c * *th)
                    .sum()
            };
            let got = t.input_jacobian(&u, &theta);
            for k in 0..6 {
                let h = 1e-4;
                let num = (error(&u.moved(k, h)) - error(&u.moved(k, -h))) / (2.0 * h);
                let err = (num - got.column(k)).norm();
                assert!(err < 1e-9, "{} column {k}: {err:e}", t.block_name());
            }
        }
    }
}
