//! The controller's scalar and geometry types, fixed in one place.
//!
//! Every algorithm computes in `f64` (`Real`): at 30 m range an `f32` keeps only ~2 µm, which is
//! fine for the sensor but makes sums over thousands of points (clustering, hull areas) drift.
//! Raw ranges stay `f32`, as they arrive from `sensor_msgs/LaserScan` and `bot_core.planar_lidar_t`.

/// The scalar type of all controller arithmetic.
pub type Real = f64;
/// A 2-D point (metres) in whichever frame the context names.
pub type Point2 = nalgebra::Point2<Real>;
/// A 2-D vector (metres).
pub type Vector2 = nalgebra::Vector2<Real>;
/// A rigid 2-D transform (rotation + translation).
pub type Isometry2 = nalgebra::Isometry2<Real>;

/// Wraps an angle to (-π, π].
///
/// `x % 2π` is `x` itself when |x| < 2π (fmod is exact), so the common case skips the libm call:
/// same bits, a tenth of the cost.
pub fn wrap_angle_rad(angle_rad: Real) -> Real {
    let two_pi = std::f64::consts::TAU;
    let mut a = if angle_rad.abs() < two_pi {
        angle_rad
    } else {
        angle_rad % two_pi
    };
    if a <= -std::f64::consts::PI {
        a += two_pi;
    } else if a > std::f64::consts::PI {
        a -= two_pi;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_keeps_half_open_interval() {
        assert_eq!(wrap_angle_rad(0.0), 0.0);
        assert!((wrap_angle_rad(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle_rad(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle_rad(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }

    /// The shortcut for |x| < 2π gives the bits `%` gives, signed zeros, NaN and ±∞ included.
    #[test]
    fn wrap_angle_shortcut_is_fmod() {
        let reference = |x: Real| {
            let mut a = x % std::f64::consts::TAU;
            if a <= -PI {
                a += std::f64::consts::TAU;
            } else if a > PI {
                a -= std::f64::consts::TAU;
            }
            a
        };
        let tau = std::f64::consts::TAU;
        let mut xs = vec![
            0.0,
            -0.0,
            PI,
            -PI,
            tau,
            -tau,
            f64::NAN,
            f64::INFINITY,
            f64::MIN_POSITIVE,
        ];
        for k in -4000..=4000 {
            let x = k as f64 * 0.00497;
            xs.extend([
                x,
                f64::from_bits(x.to_bits() + 1),
                tau.next_down(),
                -tau.next_down(),
            ]);
        }
        for x in xs {
            assert_eq!(wrap_angle_rad(x).to_bits(), reference(x).to_bits(), "{x}");
        }
    }
}
