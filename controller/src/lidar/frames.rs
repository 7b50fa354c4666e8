//! Coordinate frames of §2.1, Eq. (1)-(4), in REP-103 axes: x forward, y left, angles CCW.
//!
//! Departure from the paper: Eq. (1) writes the robot-to-world rotation as `θ − π/2` because the
//! paper's robot frame has its y axis forward (and its printed matrix has a typo, `−sin(π/2)`).
//! We use REP-103 (x forward), where the same relation is a plain rotation by the heading θ; the
//! two agree once the axes are relabelled. All transforms are nalgebra isometries.

use crate::math::{Isometry2, Point2, Real, Vector2};

/// An isometry from a pose `(x, y, yaw)`: maps points of the posed frame into the parent frame.
pub fn pose_isometry(x_m: Real, y_m: Real, yaw_rad: Real) -> Isometry2 {
    Isometry2::new(Vector2::new(x_m, y_m), yaw_rad)
}

/// Eq. (2): a beam in polar form `(L, β)` to the LiDAR's Cartesian frame, `x = L cos β`,
/// `y = L sin β`.
pub fn polar_to_lidar(range_m: Real, angle_rad: Real) -> Point2 {
    polar_to_lidar_sin_cos(range_m, angle_rad.sin_cos())
}

/// Eq. (2) with the beam angle given as its `(sin β, cos β)` (what [`Real::sin_cos`] returns),
/// for callers that keep a table of beam directions: the same bits as [`polar_to_lidar`].
#[inline]
pub fn polar_to_lidar_sin_cos(range_m: Real, (sin, cos): (Real, Real)) -> Point2 {
    Point2::new(range_m * cos, range_m * sin)
}

/// Eq. (3): a LiDAR-frame point to the robot frame, given the LiDAR pose `(x_s, y_s, φ)` on the
/// robot as `mount` (see [`pose_isometry`]).
pub fn lidar_to_robot(mount: &Isometry2, p_lidar: &Point2) -> Point2 {
    mount * p_lidar
}

/// Eq. (1): a robot-frame point to the world frame, given the robot pose `(x, y, θ)` in the world
/// as `robot_pose` (REP-103: rotation by θ, not θ − π/2; see the module doc).
pub fn robot_to_world(robot_pose: &Isometry2, p_robot: &Point2) -> Point2 {
    robot_pose * p_robot
}

/// Eq. (4): a LiDAR-frame point straight to the world frame, `world <- robot <- LiDAR`.
pub fn lidar_to_world(robot_pose: &Isometry2, mount: &Isometry2, p_lidar: &Point2) -> Point2 {
    robot_to_world(robot_pose, &lidar_to_robot(mount, p_lidar))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: Point2, x: f64, y: f64) -> bool {
        (a.x - x).abs() < 1e-12 && (a.y - y).abs() < 1e-12
    }

    #[test]
    fn eq2_polar_to_cartesian_by_hand() {
        assert!(close(polar_to_lidar(2.0, 0.0), 2.0, 0.0));
        assert!(close(polar_to_lidar(2.0, FRAC_PI_2), 0.0, 2.0));
        // L = 2, β = 30°: (√3, 1).
        assert!(close(
            polar_to_lidar(2.0, 30f64.to_radians()),
            3f64.sqrt(),
            1.0
        ));
    }

    #[test]
    fn eq3_lidar_to_robot_by_hand() {
        // LiDAR 0.1 m ahead, 0.05 m left, turned 90° CCW: its x axis is the robot's y axis.
        let mount = pose_isometry(0.1, 0.05, FRAC_PI_2);
        let p = lidar_to_robot(&mount, &Point2::new(1.0, 0.0));
        assert!(close(p, 0.1, 1.05));
        let q = lidar_to_robot(&mount, &Point2::new(0.0, 1.0));
        assert!(close(q, -0.9, 0.05));
    }

    #[test]
    fn eq1_and_eq4_compose() {
        // Robot at (3, 4) heading 90°: its forward is world +y.
        let robot = pose_isometry(3.0, 4.0, FRAC_PI_2);
        assert!(close(
            robot_to_world(&robot, &Point2::new(1.0, 0.0)),
            3.0,
            5.0
        ));
        let mount = pose_isometry(0.2, 0.0, 0.0);
        // A return 1 m straight ahead of the LiDAR is 1.2 m ahead of the robot: world (3, 5.2).
        let w = lidar_to_world(&robot, &mount, &polar_to_lidar(1.0, 0.0));
        assert!(close(w, 3.0, 5.2));
    }
}
