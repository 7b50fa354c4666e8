//! LiDAR extrinsic calibration, paper §2.1, Eq. (4): from calibration targets whose centres are
//! known in the world, and the same targets seen by the LiDAR, estimate the LiDAR pose
//! `(x_s, y_s, φ)` on the robot.
//!
//! Two steps, as the paper describes: each target's centre in the LiDAR frame by least squares
//! ([`fit_circle`]: algebraic Kåsa fit refined by geometric Gauss-Newton), then the pose by an
//! M-estimator ([`estimate_mount`]: weighted 2-D Procrustes inside iteratively reweighted least
//! squares, Huber or Tukey weights with a MAD scale), so one bad target does not spoil the result.
//! The paper names "m-estimation" without the loss; we offer both and default to Tukey (a
//! redescending loss gives a gross outlier zero weight; Huber only bounds it).

use crate::math::{Isometry2, Point2, Real, Vector2};
use serde::{Deserialize, Serialize};

/// Why a calibration could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// A target's points do not determine a circle.
    #[error("target {target}: {reason}")]
    BadCircle {
        /// Index of the target.
        target: usize,
        /// What is wrong.
        reason: String,
    },
    /// Too few or degenerate targets for a pose.
    #[error("calibration needs at least 2 targets at distinct places, {0}")]
    TooFewTargets(String),
    /// A coordinate is NaN or infinite.
    #[error("`{0}` is not finite")]
    NotFinite(String),
}

/// A circle fitted to a target's points (LiDAR frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleFit {
    /// Centre (m).
    pub center: Point2,
    /// Radius (m).
    pub radius_m: Real,
    /// Root-mean-square geometric residual (m).
    pub rms_m: Real,
}

/// Least-squares circle through `points`: Kåsa's algebraic fit (in centred coordinates, for
/// conditioning) refined by at most 50 Gauss-Newton steps on the geometric distance. Needs 3 or
/// more points that are not collinear.
pub fn fit_circle(target: usize, points: &[Point2]) -> Result<CircleFit, CalibrationError> {
    let bad = |reason: &str| CalibrationError::BadCircle {
        target,
        reason: reason.to_string(),
    };
    if points.len() < 3 {
        return Err(bad("needs at least 3 points"));
    }
    if points.iter().any(|p| !p.x.is_finite() || !p.y.is_finite()) {
        return Err(bad("has a non-finite point"));
    }
    let n = points.len() as Real;
    let mean = points.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    // Kåsa: minimise Σ (u² + v² + D u + E v + F)² over (D, E, F), u, v centred.
    let mut a = nalgebra::Matrix3::<Real>::zeros();
    let mut b = nalgebra::Vector3::<Real>::zeros();
    for p in points {
        let (u, v) = (p.x - mean.x, p.y - mean.y);
        let row = nalgebra::Vector3::new(u, v, 1.0);
        a += row * row.transpose();
        b -= row * (u * u + v * v);
    }
    let sol = a
        .lu()
        .solve(&b)
        .ok_or_else(|| bad("points are collinear"))?;
    let (cu, cv) = (-sol[0] / 2.0, -sol[1] / 2.0);
    let r2 = cu * cu + cv * cv - sol[2];
    if !(r2.is_finite() && r2 > 0.0) {
        return Err(bad("points are collinear"));
    }
    let mut c = Vector2::new(cu, cv) + mean;
    let mut r = r2.sqrt();
    // Geometric refinement: residual e_i = |p_i − c| − r.
    for _ in 0..50 {
        let mut jtj = nalgebra::Matrix3::<Real>::zeros();
        let mut jte = nalgebra::Vector3::<Real>::zeros();
        for p in points {
            let d = p.coords - c;
            let dist = d.norm();
            if dist == 0.0 {
                continue;
            }
            let j = nalgebra::Vector3::new(-d.x / dist, -d.y / dist, -1.0);
            let e = dist - r;
            jtj += j * j.transpose();
            jte += j * e;
        }
        let Some(step) = jtj.lu().solve(&(-jte)) else {
            break;
        };
        c += Vector2::new(step[0], step[1]);
        r += step[2];
        if step.norm() < 1e-12 {
            break;
        }
    }
    if !(r.is_finite() && r > 0.0 && c.x.is_finite() && c.y.is_finite()) {
        return Err(bad("fit did not converge"));
    }
    let rms = (points
        .iter()
        .map(|p| ((p.coords - c).norm() - r).powi(2))
        .sum::<Real>()
        / n)
        .sqrt();
    Ok(CircleFit {
        center: Point2::from(c),
        radius_m: r,
        rms_m: rms,
    })
}

/// The robust loss of the M-estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RobustLoss {
    /// Huber, k = 1.345 σ: outliers keep a bounded, non-zero influence.
    Huber,
    /// Tukey's biweight, c = 4.685 σ, started from the Huber solution: gross outliers get weight 0.
    #[default]
    Tukey,
}

/// The estimated LiDAR pose on the robot, with per-target diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MountEstimate {
    /// LiDAR x on the robot (m).
    pub x_m: Real,
    /// LiDAR y on the robot (m).
    pub y_m: Real,
    /// φ, LiDAR yaw on the robot (rad, CCW).
    pub yaw_rad: Real,
    /// Distance between each target's predicted and known centre (m), robot frame.
    pub residuals_m: Vec<Real>,
    /// Final IRLS weight of each target (0 = rejected).
    pub weights: Vec<Real>,
    /// IRLS iterations used.
    pub iterations: usize,
}

/// Smallest residual scale the weights use (m): keeps exact data from dividing by zero.
const MIN_SCALE_M: Real = 1e-4;

/// Eq. (4) inverted by an M-estimator: finds the mount `M` (robot <- LiDAR) minimising
/// `Σ ρ(|M·p_i − P⁻¹·w_i|)`, where `p_i` are target centres in the LiDAR frame, `w_i` the same
/// targets in the world and `P` the robot pose in the world during calibration.
///
/// Each IRLS step solves the weighted 2-D Procrustes problem in closed form
/// (`φ = atan2(Σ w p'×q', Σ w p'·q')`, `t = q̄ − R p̄`); the weights come from the residuals, with
/// scale `σ = 1.4826·median|r|` (at least 0.1 mm). At most 100 iterations per loss.
pub fn estimate_mount(
    robot_pose: &Isometry2,
    lidar_centres: &[Point2],
    world_centres: &[Point2],
    loss: RobustLoss,
) -> Result<MountEstimate, CalibrationError> {
    if lidar_centres.len() != world_centres.len() {
        return Err(CalibrationError::TooFewTargets(format!(
            "got {} LiDAR centres for {} world centres",
            lidar_centres.len(),
            world_centres.len()
        )));
    }
    for (i, (p, w)) in lidar_centres.iter().zip(world_centres).enumerate() {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(CalibrationError::NotFinite(format!("targets[{i}].lidar")));
        }
        if !(w.x.is_finite() && w.y.is_finite()) {
            return Err(CalibrationError::NotFinite(format!("targets[{i}].world")));
        }
    }
    let q: Vec<Point2> = world_centres
        .iter()
        .map(|w| robot_pose.inverse_transform_point(w))
        .collect();
    let p = lidar_centres;
    let n = p.len();
    if n < 2 {
        return Err(CalibrationError::TooFewTargets(format!("got {n}")));
    }
    let spread = p.iter().map(|a| (a - p[0]).norm()).fold(0.0, Real::max);
    if spread < 1e-6 {
        return Err(CalibrationError::TooFewTargets(
            "all LiDAR centres coincide".into(),
        ));
    }
    let mut weights = vec![1.0; n];
    let mut pose = procrustes(p, &q, &weights)
        .ok_or_else(|| CalibrationError::TooFewTargets("weighted targets are degenerate".into()))?;
    let mut iterations = 0;
    let stages: &[RobustLoss] = match loss {
        RobustLoss::Huber => &[RobustLoss::Huber],
        RobustLoss::Tukey => &[RobustLoss::Huber, RobustLoss::Tukey],
    };
    for &stage in stages {
        for _ in 0..100 {
            iterations += 1;
            let res = residuals(&pose, p, &q);
            let scale = (1.4826 * median(&res)).max(MIN_SCALE_M);
            for (w, r) in weights.iter_mut().zip(&res) {
                *w = match stage {
                    RobustLoss::Huber => {
                        let k = 1.345 * scale;
                        if *r <= k { 1.0 } else { k / r }
                    }
                    RobustLoss::Tukey => {
                        let c = 4.685 * scale;
                        if *r < c {
                            (1.0 - (r / c).powi(2)).powi(2)
                        } else {
                            0.0
                        }
                    }
                };
            }
            let Some(next) = procrustes(p, &q, &weights) else {
                break;
            };
            let change = (next.translation.vector - pose.translation.vector).norm()
                + (next.rotation.angle() - pose.rotation.angle()).abs();
            pose = next;
            if change < 1e-12 {
                break;
            }
        }
    }
    Ok(MountEstimate {
        x_m: pose.translation.vector.x,
        y_m: pose.translation.vector.y,
        yaw_rad: pose.rotation.angle(),
        residuals_m: residuals(&pose, p, &q),
        weights,
        iterations,
    })
}

/// Weighted closed-form 2-D rigid fit `q ≈ R p + t`; `None` if the weights leave no spread.
fn procrustes(p: &[Point2], q: &[Point2], w: &[Real]) -> Option<Isometry2> {
    let sw: Real = w.iter().sum();
    if sw <= 0.0 {
        return None;
    }
    let pm = p
        .iter()
        .zip(w)
        .fold(Vector2::zeros(), |a, (x, wi)| a + x.coords * *wi)
        / sw;
    let qm = q
        .iter()
        .zip(w)
        .fold(Vector2::zeros(), |a, (x, wi)| a + x.coords * *wi)
        / sw;
    let (mut s_dot, mut s_cross) = (0.0, 0.0);
    for ((a, b), wi) in p.iter().zip(q).zip(w) {
        let (da, db) = (a.coords - pm, b.coords - qm);
        s_dot += wi * da.dot(&db);
        s_cross += wi * (da.x * db.y - da.y * db.x);
    }
    if s_dot == 0.0 && s_cross == 0.0 {
        return None;
    }
    let yaw = s_cross.atan2(s_dot);
    let rot = nalgebra::Rotation2::new(yaw);
    let t = qm - rot * pm;
    Some(Isometry2::new(t, yaw))
}

fn residuals(pose: &Isometry2, p: &[Point2], q: &[Point2]) -> Vec<Real> {
    p.iter()
        .zip(q)
        .map(|(a, b)| (pose * a - b).norm())
        .collect()
}

fn median(values: &[Real]) -> Real {
    let mut v = values.to_vec();
    v.sort_unstable_by(Real::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lidar::frames::pose_isometry;

    fn arc(cx: f64, cy: f64, r: f64, from: f64, to: f64, n: usize) -> Vec<Point2> {
        (0..n)
            .map(|k| {
                let a = from + (to - from) * k as f64 / (n - 1) as f64;
                Point2::new(cx + r * a.cos(), cy + r * a.sin())
            })
            .collect()
    }

    #[test]
    fn circle_fit_recovers_a_half_circle() {
        let pts = arc(2.0, -1.0, 0.1, 1.0, 1.0 + std::f64::consts::PI, 40);
        let fit = fit_circle(0, &pts).unwrap();
        assert!((fit.center.x - 2.0).abs() < 1e-9);
        assert!((fit.center.y + 1.0).abs() < 1e-9);
        assert!((fit.radius_m - 0.1).abs() < 1e-9);
    }

    #[test]
    fn circle_fit_rejects_collinear_and_short_input() {
        let line: Vec<Point2> = (0..5)
            .map(|i| Point2::new(i as f64, 2.0 * i as f64))
            .collect();
        assert!(matches!(
            fit_circle(3, &line),
            Err(CalibrationError::BadCircle { target: 3, .. })
        ));
        assert!(fit_circle(0, &line[..2]).is_err());
    }

    fn setup(mount: &Isometry2, robot: &Isometry2, world: &[Point2]) -> Vec<Point2> {
        // The LiDAR sees world target w at M⁻¹ P⁻¹ w.
        world
            .iter()
            .map(|w| mount.inverse_transform_point(&robot.inverse_transform_point(w)))
            .collect()
    }

    #[test]
    fn exact_targets_give_the_exact_pose() {
        let mount = pose_isometry(0.12, -0.03, 0.2);
        let robot = pose_isometry(1.0, 2.0, 0.7);
        let world = [
            Point2::new(3.0, 2.0),
            Point2::new(2.0, 4.5),
            Point2::new(-0.5, 3.0),
            Point2::new(1.0, 0.0),
        ];
        let seen = setup(&mount, &robot, &world);
        for loss in [RobustLoss::Huber, RobustLoss::Tukey] {
            let est = estimate_mount(&robot, &seen, &world, loss).unwrap();
            assert!((est.x_m - 0.12).abs() < 1e-9, "{est:?}");
            assert!((est.y_m + 0.03).abs() < 1e-9);
            assert!((est.yaw_rad - 0.2).abs() < 1e-9);
        }
    }

    #[test]
    fn one_bad_target_does_not_spoil_tukey() {
        let mount = pose_isometry(0.15, 0.02, -0.1);
        let robot = pose_isometry(0.0, 0.0, 0.0);
        let world = [
            Point2::new(2.0, 0.0),
            Point2::new(2.0, 1.5),
            Point2::new(0.5, 2.0),
            Point2::new(-1.0, 1.0),
            Point2::new(1.0, -2.0),
        ];
        let mut seen = setup(&mount, &robot, &world);
        // Small noise on the good targets, 0.5 m error on one target.
        let noise = [0.002, -0.001, 0.0015, -0.002, 0.001];
        for (p, e) in seen.iter_mut().zip(noise) {
            p.x += e;
            p.y -= e;
        }
        seen[2].x += 0.5;
        let ls = {
            let w = vec![1.0; 5];
            let q: Vec<Point2> = world.to_vec();
            procrustes(&seen, &q, &w).unwrap()
        };
        let ls_err = (ls.translation.vector - Vector2::new(0.15, 0.02)).norm();
        let est = estimate_mount(&robot, &seen, &world, RobustLoss::Tukey).unwrap();
        let err = (Vector2::new(est.x_m, est.y_m) - Vector2::new(0.15, 0.02)).norm();
        assert!(
            ls_err > 0.05,
            "plain least squares should be spoiled: {ls_err}"
        );
        assert!(err < 0.005, "robust error {err}: {est:?}");
        assert!((est.yaw_rad + 0.1).abs() < 0.005);
        assert_eq!(est.weights[2], 0.0);
    }

    #[test]
    fn degenerate_targets_are_errors() {
        let robot = pose_isometry(0.0, 0.0, 0.0);
        let p = [Point2::new(1.0, 1.0)];
        assert!(estimate_mount(&robot, &p, &p, RobustLoss::Tukey).is_err());
        let same = [Point2::new(1.0, 1.0), Point2::new(1.0, 1.0)];
        assert!(estimate_mount(&robot, &same, &same, RobustLoss::Huber).is_err());
        let nan = [Point2::new(f64::NAN, 1.0), Point2::new(1.0, 1.0)];
        assert!(matches!(
            estimate_mount(&robot, &nan, &same, RobustLoss::Huber),
            Err(CalibrationError::NotFinite(_))
        ));
    }
}
