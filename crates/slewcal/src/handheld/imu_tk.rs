//! imu_tk's calibration files (`CalibratedTriad_::save` and `load`, imu_tk's
//! `include/imu_tk/calibration.h`): one file per triad, the misalignment matrix T, the scale
//! matrix K and the bias vector B, each printed by Eigen's `operator<<` (the coefficients of
//! a matrix right-aligned to one width, one space between them, a row per line) and followed
//! by a blank line. `load` reads 9, 9 and 3 numbers, the matrices row-major. A reading X is
//! calibrated as `T K (X − B)`.
//!
//! **From slewcal's model.** slewcal compensates `u = M (ũ − b)` with `M = (I + δK)⁻¹`
//! ([`super::batch`]), the platform frame P that of the accelerometer triad with δK_a lower
//! triangular (x along the accelerometer x axis). imu_tk's accelerometer T is unit upper
//! triangular, its frame B has z along the accelerometer z axis. The QR factorization
//! `M_a = Q U` (U upper triangular with a positive diagonal, Q a rotation) gives both: B is
//! P turned by `R = Qᵀ` (`u_B = R u_P`), `K_a = diag(U)`, `T_a = U K_a⁻¹`. The gyro's
//! compensation in B is `G = R M_g`, `K_g = diag(G)`, `T_g = G K_g⁻¹` (imu_tk's gyro T is a
//! full matrix with a unit diagonal). B is b in both. The rotation R is returned with the
//! files: what a user must apply to carry slewcal's platform frame to imu_tk's.

use nalgebra::{Matrix3, Vector3};

/// The accelerometer file's name, beside `calibration.json`.
pub const IMU_TK_ACC_CALIB: &str = "imu_tk_acc.calib";
/// The gyro file's name.
pub const IMU_TK_GYRO_CALIB: &str = "imu_tk_gyro.calib";

/// One triad as imu_tk keeps it: `T K (X − B)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuTkTriad {
    /// T, the misalignment matrix (unit diagonal).
    pub misalignment: Matrix3<f64>,
    /// K, diagonal.
    pub scale: Matrix3<f64>,
    /// B, in the reading's unit.
    pub bias: Vector3<f64>,
}

impl ImuTkTriad {
    /// The compensation `T K`.
    pub fn compensation(&self) -> Matrix3<f64> {
        self.misalignment * self.scale
    }
}

/// Both triads in imu_tk's frame B, and the rotation `R` from slewcal's platform frame P to B
/// (`u_B = R u_P`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuTkCalibration {
    pub accel: ImuTkTriad,
    pub gyro: ImuTkTriad,
    pub c_p_to_b: Matrix3<f64>,
}

/// T and K of a compensation G with a nonzero diagonal: `K = diag(G)`, `T = G K⁻¹`.
fn split(g: &Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let k = Matrix3::from_diagonal(&g.diagonal());
    let mut t = *g;
    for j in 0..3 {
        let d = g[(j, j)];
        for i in 0..3 {
            t[(i, j)] /= d;
        }
    }
    (t, k)
}

/// imu_tk's files of slewcal's compensations `u = M (ũ − b)` of both triads (module doc).
pub fn from_compensation(
    m_a: &Matrix3<f64>,
    b_a: &Vector3<f64>,
    m_g: &Matrix3<f64>,
    b_g: &Vector3<f64>,
) -> ImuTkCalibration {
    let qr = m_a.qr();
    let (mut q, mut u) = (qr.q(), qr.r());
    // A positive diagonal of U (flip a column of Q with its row of U).
    for i in 0..3 {
        if u[(i, i)] < 0.0 {
            for j in 0..3 {
                u[(i, j)] = -u[(i, j)];
                q[(j, i)] = -q[(j, i)];
            }
        }
    }
    let r = q.transpose();
    let (t_a, k_a) = split(&u);
    let (t_g, k_g) = split(&(r * m_g));
    ImuTkCalibration {
        accel: ImuTkTriad {
            misalignment: t_a,
            scale: k_a,
            bias: *b_a,
        },
        gyro: ImuTkTriad {
            misalignment: t_g,
            scale: k_g,
            bias: *b_g,
        },
        c_p_to_b: r,
    }
}

/// Eigen's `operator<<` of a matrix: every coefficient right-aligned to the widest one's
/// width, one space between, a row per line (no newline after the last row).
fn eigen_text(rows: &[Vec<f64>]) -> String {
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|r| r.iter().map(|v| format!("{v}")).collect())
        .collect();
    let width = cells.iter().flatten().map(|c| c.len()).max().unwrap_or(0);
    cells
        .iter()
        .map(|r| {
            r.iter()
                .map(|c| format!("{c:>width$}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn matrix_rows(m: &Matrix3<f64>) -> Vec<Vec<f64>> {
    (0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect())
        .collect()
}

/// A triad's `.calib` text, as imu_tk's `save` writes it (each number with the shortest text
/// that reads back to the same double, where imu_tk's stream keeps six digits).
pub fn format_calib(t: &ImuTkTriad) -> String {
    let bias: Vec<Vec<f64>> = t.bias.iter().map(|&b| vec![b]).collect();
    format!(
        "{}\n\n{}\n\n{}\n\n",
        eigen_text(&matrix_rows(&t.misalignment)),
        eigen_text(&matrix_rows(&t.scale)),
        eigen_text(&bias)
    )
}

/// Why a `.calib` text was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibError {
    #[error("line {line}: `{text}` is not a number")]
    NotANumber { line: usize, text: String },
    #[error("line {line}: {value} is not finite; allowed: finite numbers")]
    NotFinite { line: usize, value: f64 },
    #[error(
        "{found} numbers; allowed: 21 (the misalignment matrix's 9, the scale matrix's 9, \
         the bias's 3)"
    )]
    Count { found: usize },
}

/// Read a `.calib` text as imu_tk's `load` does: the first 21 whitespace-separated numbers,
/// T and K row-major, then B. Anything after them is refused (imu_tk ignores it; a longer
/// file is not one it wrote).
pub fn parse_calib(text: &str) -> Result<ImuTkTriad, CalibError> {
    let mut values = Vec::with_capacity(21);
    for (k, line) in text.lines().enumerate() {
        for token in line.split_whitespace() {
            let v: f64 = token.parse().map_err(|_| CalibError::NotANumber {
                line: k + 1,
                text: token.to_string(),
            })?;
            if !v.is_finite() {
                return Err(CalibError::NotFinite {
                    line: k + 1,
                    value: v,
                });
            }
            values.push(v);
        }
    }
    if values.len() != 21 {
        return Err(CalibError::Count {
            found: values.len(),
        });
    }
    Ok(ImuTkTriad {
        misalignment: Matrix3::from_row_slice(&values[0..9]),
        scale: Matrix3::from_row_slice(&values[9..18]),
        bias: Vector3::new(values[18], values[19], values[20]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factorization_rebuilds_both_compensations_in_the_turned_frame() {
        let k_a = Matrix3::new(0.01, 0.0, 0.0, 0.004, -0.008, 0.0, -0.006, 0.003, 0.012);
        let m_a = (Matrix3::identity() + k_a).try_inverse().unwrap();
        let m_g = (Matrix3::identity()
            + Matrix3::new(
                0.02, 0.01, -0.015, -0.012, 0.005, 0.007, 0.011, -0.004, -0.01,
            ))
        .try_inverse()
        .unwrap();
        let c = from_compensation(&m_a, &Vector3::new(0.1, -0.2, 0.3), &m_g, &Vector3::zeros());
        let r = c.c_p_to_b;
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-14);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
        // T_a unit upper triangular, K diagonal.
        let t = c.accel.misalignment;
        for i in 0..3 {
            assert!((t[(i, i)] - 1.0).abs() < 1e-15);
            for j in 0..i {
                assert!(t[(i, j)].abs() < 1e-15, "T_a[{i}][{j}] = {}", t[(i, j)]);
            }
        }
        assert!((c.accel.compensation() - r * m_a).norm() < 1e-14);
        assert!((c.gyro.compensation() - r * m_g).norm() < 1e-14);
        for i in 0..3 {
            assert!((c.gyro.misalignment[(i, i)] - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn bad_texts_name_the_line() {
        assert_eq!(
            parse_calib("1 0 0\n0 x 0"),
            Err(CalibError::NotANumber {
                line: 2,
                text: "x".into()
            })
        );
        assert_eq!(parse_calib("1 2 3"), Err(CalibError::Count { found: 3 }));
        assert!(matches!(
            parse_calib("1 0 inf"),
            Err(CalibError::NotFinite { line: 1, .. })
        ));
    }
}
