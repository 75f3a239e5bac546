//! Small dense linear algebra the hot paths need: a 3×3 inverse by cofactors with a single
//! division (the simulator's plant inverts J and M 80 000 times a simulated second).

use nalgebra::Matrix3;

/// A⁻¹ by the adjugate, one reciprocal of det A; `None` when det A is zero or not finite.
#[inline]
pub fn inverse3(a: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let c00 = a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)];
    let c01 = a[(1, 2)] * a[(2, 0)] - a[(1, 0)] * a[(2, 2)];
    let c02 = a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)];
    let det = a[(0, 0)] * c00 + a[(0, 1)] * c01 + a[(0, 2)] * c02;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let s = 1.0 / det;
    Some(Matrix3::new(
        c00 * s,
        (a[(0, 2)] * a[(2, 1)] - a[(0, 1)] * a[(2, 2)]) * s,
        (a[(0, 1)] * a[(1, 2)] - a[(0, 2)] * a[(1, 1)]) * s,
        c01 * s,
        (a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)]) * s,
        (a[(0, 2)] * a[(1, 0)] - a[(0, 0)] * a[(1, 2)]) * s,
        c02 * s,
        (a[(0, 1)] * a[(2, 0)] - a[(0, 0)] * a[(2, 1)]) * s,
        (a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)]) * s,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inverse_times_the_matrix_is_the_identity_and_singular_is_none() {
        let a = Matrix3::new(4.0, -2.0, 1.0, 3.0, 6.0, -4.0, 2.0, 1.0, 8.0);
        let inv = inverse3(&a).unwrap();
        assert!((inv * a - Matrix3::identity()).norm() < 1e-14);
        assert!((inv - a.try_inverse().unwrap()).norm() < 1e-15);
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
        assert!(inverse3(&singular).is_none());
    }
}
