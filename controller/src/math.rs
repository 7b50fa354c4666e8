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
pub fn wrap_angle_rad(angle_rad: Real) -> Real {
    let two_pi = std::f64::consts::TAU;
    let mut a = angle_rad % two_pi;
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
}
