//! The thesis's matrix notation (Becker 2005, eq. 2.16–2.18).
//!
//! * `[a×]` — the cross-product matrix, `skew(a) * b == a.cross(&b)` (eq. 2.18);
//! * `û` — `diag(u)` (eq. 2.16);
//! * `ũ` — the symmetric zero-diagonal matrix `[[0,u3,u2],[u3,0,u1],[u2,u1,0]]` (eq. 2.17),
//!   the sensitivity of a reading to the non-orthogonality triple.

use nalgebra::{Matrix3, Vector3};

/// `[a×]`, eq. 2.18.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `û = diag(u)`, eq. 2.16.
pub fn hat(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(u)
}

/// `ũ`, eq. 2.17.
pub fn tilde(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, u.z, u.y, u.z, 0.0, u.x, u.y, u.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(0.3, -1.2, 2.5);
        let b = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
        assert!((skew(&a) + skew(&a).transpose()).norm() == 0.0);
    }

    #[test]
    fn tilde_matches_eq_2_17() {
        let u = Vector3::new(1.0, 2.0, 3.0);
        let t = tilde(&u);
        assert_eq!(t, t.transpose());
        assert_eq!(t[(0, 1)], 3.0);
        assert_eq!(t[(0, 2)], 2.0);
        assert_eq!(t[(1, 2)], 1.0);
        assert_eq!(t.diagonal(), Vector3::zeros());
        assert_eq!(hat(&u).diagonal(), u);
    }
}
