//! Orientation: the paper's ZXZ Euler angles (equation 1), their rate map E (equations 3-4), and
//! conversions to and from rotation matrices and unit quaternions.
//!
//! Inside the crate, orientation is a rotation matrix and angular velocity a vector in the base
//! frame; Euler angles are offered only at the edges. ZXZ angles are singular at theta = 0, the
//! platform's home orientation (NOTES.md), so nothing in the crate inverts E except
//! [`euler_zxz_rates_from_angular_velocity`], which refuses to near the singularity.

use crate::error::{Error, Result};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Rotation matrix `R = Rz(phi) Rx(theta) Rz(psi)` from ZXZ Euler angles (rad), equation (1).
///
/// Equation (1) as printed has element (2,2) as `-s psi c phi + c theta c phi c psi`; the correct
/// element is `-s phi s psi + c theta c phi c psi` (NOTES.md), which this product gives.
/// `R` maps vectors from the platform frame P to the base frame B.
pub fn rotation_from_euler_zxz(phi: f64, theta: f64, psi: f64) -> Rotation3<f64> {
    let (sf, cf) = libm::sincos(phi);
    let (st, ct) = libm::sincos(theta);
    let (sp, cp) = libm::sincos(psi);
    Rotation3::from_matrix_unchecked(Matrix3::new(
        cf * cp - ct * sf * sp,
        -cf * sp - ct * sf * cp,
        st * sf,
        sf * cp + ct * cf * sp,
        -sf * sp + ct * cf * cp,
        -st * cf,
        st * sp,
        st * cp,
        ct,
    ))
}

/// ZXZ Euler angles `(phi, theta, psi)` (rad) of a rotation, with theta in [0, pi].
///
/// At theta = 0 or pi only phi + psi (or phi - psi) is defined; psi is then set to 0 and the
/// whole turn is given to phi. The round trip `rotation_from_euler_zxz(euler_zxz(R)) = R` holds
/// everywhere.
pub fn euler_zxz_from_rotation(rotation: &Rotation3<f64>) -> [f64; 3] {
    let r = rotation.matrix();
    let ct = r[(2, 2)].clamp(-1.0, 1.0);
    let st = libm::hypot(r[(2, 0)], r[(2, 1)]);
    let theta = libm::atan2(st, ct);
    if st > 1e-12 {
        let phi = libm::atan2(r[(0, 2)], -r[(1, 2)]);
        let psi = libm::atan2(r[(2, 0)], r[(2, 1)]);
        [phi, theta, psi]
    } else {
        // theta = 0: R = Rz(phi + psi); theta = pi: R = Rz(phi - psi) Rx(pi). Either way the
        // first column gives the one defined angle; put it all in phi.
        [libm::atan2(r[(1, 0)], r[(0, 0)]), theta, 0.0]
    }
}

/// The map E with `omega_base = E(phi, theta) [phi_dot, theta_dot, psi_dot]` (rad/s), the lower
/// block of `J2^-1` in equation (4), whose printed form lost a row (NOTES.md).
///
/// `E = [[0, c phi, s phi s theta], [0, s phi, -c phi s theta], [1, 0, c theta]]`,
/// `det E = -sin theta`: singular at the home orientation.
pub fn euler_zxz_rate_matrix(phi: f64, theta: f64) -> Matrix3<f64> {
    let (sf, cf) = libm::sincos(phi);
    let (st, ct) = libm::sincos(theta);
    Matrix3::new(0.0, cf, sf * st, 0.0, sf, -cf * st, 1.0, 0.0, ct)
}

/// Angular velocity in the base frame (rad/s) from ZXZ angles (rad) and their rates (rad/s).
/// Defined everywhere, including at the singularity.
pub fn angular_velocity_from_euler_zxz_rates(euler: [f64; 3], rates: [f64; 3]) -> Vector3<f64> {
    euler_zxz_rate_matrix(euler[0], euler[1]) * Vector3::from(rates)
}

/// ZXZ Euler rates (rad/s) from the angular velocity in the base frame (rad/s): `E^-1 omega`.
///
/// Refused with [`Error::EulerSingular`] where `|sin theta| < min_sin_theta`, which includes the
/// home orientation; there the same angular velocity has no (or infinitely many) Euler rates.
pub fn euler_zxz_rates_from_angular_velocity(
    euler: [f64; 3],
    omega_base: &Vector3<f64>,
    min_sin_theta: f64,
) -> Result<[f64; 3]> {
    let (sf, cf) = libm::sincos(euler[0]);
    let (st, ct) = libm::sincos(euler[1]);
    if !(st.abs() >= min_sin_theta) {
        return Err(Error::EulerSingular {
            sin_theta: st.abs(),
            limit: min_sin_theta,
        });
    }
    let (wx, wy, wz) = (omega_base.x, omega_base.y, omega_base.z);
    // Closed-form inverse of E.
    let psi_dot = (sf * wx - cf * wy) / st;
    let theta_dot = cf * wx + sf * wy;
    let phi_dot = wz - ct * psi_dot;
    Ok([phi_dot, theta_dot, psi_dot])
}

/// Unit quaternion `(w, x, y, z)` (scalar first, as MuJoCo) of a rotation.
pub fn quaternion_from_rotation(rotation: &Rotation3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(rotation);
    [q.w, q.i, q.j, q.k]
}

/// Rotation from a quaternion `(w, x, y, z)`; it is normalized first. Refused if its norm is
/// not finite or below 1e-9.
pub fn rotation_from_quaternion(q: [f64; 4]) -> Result<Rotation3<f64>> {
    let norm = libm::sqrt(q.iter().map(|c| c * c).sum::<f64>());
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(Error::InvalidInput {
            what: "quaternion",
            rule: "must be finite with a norm above 1e-9",
        });
    }
    let uq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    Ok(uq.to_rotation_matrix())
}

/// Checks that a matrix is a rotation: finite, orthonormal and right-handed within `tol`.
pub fn rotation_from_matrix(m: &Matrix3<f64>, tol: f64) -> Result<Rotation3<f64>> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(Error::InvalidInput {
            what: "rotation",
            rule: "must be finite",
        });
    }
    let err = (m.transpose() * m - Matrix3::identity()).abs().max();
    if !(err <= tol) || m.determinant() <= 0.0 {
        return Err(Error::InvalidInput {
            what: "rotation",
            rule: "must be orthonormal with determinant +1",
        });
    }
    Ok(Rotation3::from_matrix_unchecked(*m))
}

/// Rotation by the rotation vector `v` (axis times angle, rad): the exponential map.
pub fn rotation_exp(v: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::new(*v)
}

/// The rotation vector of `r` (axis times angle, rad, angle in `[0, pi]`): the logarithm,
/// [`rotation_exp`]'s inverse, accurate at every angle.
///
/// nalgebra's `Rotation3::scaled_axis` reads the axis from the matrix's skew part, which
/// vanishes at a half turn: `diag(1, -1, -1)` gave the identity's zero vector, a half turn
/// about `(1, 1, 0)` NaN, and near one the axis lost its digits (nalgebra issue #1382). Here
/// through the unit quaternion `(w, u)` (from the matrix by nalgebra's Shepperd-type method,
/// taken with `w >= 0`): `2 atan2(|u|, w) u / |u|`, `2 u / w` for `|u|` below 1e-150 (where
/// the two agree to rounding). At a half turn either axis sign is the same rotation.
pub fn rotation_log(r: &Rotation3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(r);
    let (w, u) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = u.norm();
    if s < 1e-150 {
        return u * (2.0 / w);
    }
    u * (2.0 * libm::atan2(s, w) / s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn axes() -> [Vector3<f64>; 6] {
        [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(1.0, 1.0, 0.0).normalize(),
            Vector3::new(1.0, -2.0, 3.0).normalize(),
            Vector3::new(-0.3, 0.1, -0.9).normalize(),
        ]
    }

    #[test]
    fn regression_the_rotation_vector_of_a_half_turn_was_zero_or_nan() {
        // diag(1, -1, -1) is a half turn about x: nalgebra's scaled_axis gave [0, 0, 0].
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_diagonal(&Vector3::new(
            1.0, -1.0, -1.0,
        )));
        let v = rotation_log(&r);
        assert!(
            (v.norm() - PI).abs() < 1e-15 && (v.x.abs() - PI).abs() < 1e-15,
            "{v}"
        );
        for a in axes() {
            // Built from the matrix itself (2 a a^T - I), as a user's matrix would be.
            let m = a * a.transpose() * 2.0 - Matrix3::identity();
            let v = rotation_log(&Rotation3::from_matrix_unchecked(m));
            assert!(v.iter().all(|c| c.is_finite()), "{a}: {v}");
            assert!((v.norm() - PI).abs() < 1e-12, "{a}: {v}");
            assert!(v.normalize().dot(&a).abs() > 1.0 - 1e-12, "{a}: {v}");
        }
    }

    #[test]
    fn regression_the_rotation_vector_of_a_small_rotation_lost_its_digits() {
        // The log inverts the exponential to rounding at every angle, 0 to pi.
        let angles = [
            0.0,
            1e-300,
            1e-160,
            1e-12,
            1e-6,
            0.3,
            1.0,
            2.0,
            3.0,
            PI - 1e-6,
            PI - 1e-12,
        ];
        for a in axes() {
            for &t in &angles {
                let v = a * t;
                let back = rotation_log(&rotation_exp(&v));
                // Measured: at most 2.2e-16 relative; nalgebra's own scaled_axis 4.4e-5 at
                // 1e-6 rad, all of it (zero) at 1e-12 rad, 4.6e-5 at 1e-12 rad short of pi.
                assert!((back - v).norm() <= 1e-15 * t, "{a} {t}: {back} vs {v}");
            }
        }
    }
}
