//! The LiDAR half of the controller: scan → improved median filter (Eq. 5) → points in the robot
//! frame (Eq. 2-3) → density-peak clusters (Eq. 9-11) → Graham hull and rotating-calipers
//! diameter → danger circles (§3.2) → polar histogram, H(i) (Eq. 12), passable intervals,
//! direction and speed (§3.3.1).
//!
//! [`LidarPipeline`] owns every buffer; after the first scans of a given size `process` allocates
//! nothing new. Same config and inputs give bit-identical outcomes.

use crate::cluster::DensityPeaks;
use crate::config::{Config, ConfigError, Validate};
use crate::geometry::convex_hull::graham_scan_into;
use crate::geometry::{danger_circle, rotating_calipers_diameter};
use crate::lidar::ScanView;
use crate::lidar::frames::{lidar_to_robot, polar_to_lidar_sin_cos};
use crate::lidar::median::MedianFilter;
use crate::math::{Isometry2, Point2};
use crate::planner::histogram::inflate;
use crate::planner::{InflatedObstacle, Planner, PolarHistogram, Sector};
use std::f64::consts::TAU;

pub use crate::planner::PassableInterval;

/// A scan (or request) the pipeline refuses, naming the offending `sensor_msgs/LaserScan` field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// The configuration the pipeline was built with is out of range.
    #[error("invalid configuration: {0}")]
    Config(#[from] ConfigError),
    /// `ranges` has no beams.
    #[error("`ranges` is empty")]
    Empty,
    /// A scalar field is NaN or infinite.
    #[error("`{field}` must be finite, got {value}")]
    NotFinite {
        /// Field name (`angle_min`, `angle_increment`, `range_min`, `range_max`, `target_rad`,
        /// `rotation_since_last_rad`).
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// `angle_increment` is zero or negative.
    #[error("`angle_increment` must be > 0, got {0}")]
    BadIncrement(f64),
    /// The beams cover more than one turn.
    #[error("`angle_increment` × {beams} beams = {span_rad} rad covers more than 360°")]
    TooWide {
        /// Beam count.
        beams: usize,
        /// Angular span (rad).
        span_rad: f64,
    },
    /// `range_min`/`range_max` are not `0 ≤ range_min < range_max`.
    #[error("`range_min` ({min}) and `range_max` ({max}) must satisfy 0 <= range_min < range_max")]
    BadRangeLimits {
        /// range_min (m).
        min: f64,
        /// range_max (m).
        max: f64,
    },
    /// `intensities` is present with a different length.
    #[error("`intensities` has {intensities} entries but `ranges` has {ranges}")]
    IntensitiesLength {
        /// Length of `ranges`.
        ranges: usize,
        /// Length of `intensities`.
        intensities: usize,
    },
}

/// What the planner is asked for, robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlannerRequest {
    /// Desired direction of travel (rad, CCW, 0 = straight ahead), e.g. the guide track's.
    pub target_rad: f64,
    /// Robot yaw change since the previous scan (rad, from odometry; 0 if unknown): keeps the
    /// remembered previous direction of the VFH+ cost in the current robot frame.
    pub rotation_since_last_rad: f64,
}

/// One obstacle: a cluster with its danger circle, robot frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Obstacle {
    /// Cluster label (0, 1, ... in the order of the density peaks).
    pub label: u32,
    /// Danger-circle centre (m), robot frame.
    pub center: Point2,
    /// Danger-circle radius (m), before inflation.
    pub danger_radius_m: f64,
    /// d_max, the cluster's largest diameter (m).
    pub diameter_m: f64,
    /// Number of scan points in the cluster.
    pub point_count: usize,
    /// The cluster's density peak (DPC centre), robot frame.
    pub peak: Point2,
    /// Scan indices of the members, ascending.
    pub members: Vec<u32>,
    /// Convex hull (Graham scan), counter-clockwise, robot frame.
    pub hull: Vec<Point2>,
}

/// Everything one scan produced.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LidarOutcome {
    /// Ranges after the improved median filter (Eq. 5); invalid returns are copied unchanged.
    pub filtered_ranges_m: Vec<f32>,
    /// Every valid filtered return in the robot frame (Eq. 2-3).
    pub points: Vec<Point2>,
    /// Scan index of each entry of `points`.
    pub point_beams: Vec<u32>,
    /// The cut-off distance d_c of this scan's clustering (m).
    pub dc_m: f64,
    /// Number of points inside the clustering region of interest.
    pub roi_points: usize,
    /// Obstacles (clusters with at least `cluster.min_points` points).
    pub obstacles: Vec<Obstacle>,
    /// The polar histogram with H(i).
    pub histogram: Vec<Sector>,
    /// Passable intervals, CCW, robot frame.
    pub intervals: Vec<PassableInterval>,
    /// True when no sector is clear to the look-ahead and `intervals` are only free of Eq. (12)
    /// blocks (the robot creeps).
    pub creeping: bool,
    /// Chosen direction (rad, robot frame); `None` when nothing is passable.
    pub direction_rad: Option<f64>,
    /// True when the chosen direction lies outside the dynamic-constraint angle (turn on the spot).
    pub turn_in_place: bool,
    /// Forward speed (m/s) from the speed law.
    pub speed_mps: f64,
    /// Clearance (m) straight ahead to the nearest inflated obstacle.
    pub nearest_ahead_m: Option<f64>,
}

/// The LiDAR pipeline with its reusable buffers and planner state.
#[derive(Debug, Clone)]
pub struct LidarPipeline {
    config: Config,
    config_error: Option<ConfigError>,
    mount: Isometry2,
    median: MedianFilter,
    beam_dirs: BeamDirections,
    dpc: DensityPeaks,
    roi: Vec<Point2>,
    roi_beams: Vec<u32>,
    hull_scratch: Vec<(u64, u32)>,
    /// Members' points grouped by cluster: cluster `l` is `member_start[l]..member_start[l + 1]`.
    member_points: Vec<Point2>,
    member_start: Vec<usize>,
    /// Next free slot per cluster while `member_points` is filled.
    member_fill: Vec<usize>,
    inflated: Vec<InflatedObstacle>,
    /// Obstacle records not used by the current scan, kept with their buffers for reuse.
    spare_obstacles: Vec<Obstacle>,
    histogram: PolarHistogram,
    planner: Planner,
    outcome: LidarOutcome,
}

/// `sin_cos` of each beam's angle `angle_min + i·increment`, computed on first use and kept while
/// the scan geometry (first angle, increment, beam count) stays the same: bit for bit what
/// [`polar_to_lidar`](crate::lidar::frames::polar_to_lidar) computes, without a `sin_cos` per point per scan.
#[derive(Debug, Clone, Default)]
struct BeamDirections {
    /// (angle_min bits, increment bits, beams) the table is for.
    key: (u64, u64, usize),
    /// (sin, cos); NaN sin = not computed yet.
    table: Vec<(f64, f64)>,
}

impl BeamDirections {
    /// Forgets the table if `scan`'s geometry differs from the one it was made for.
    fn prepare(&mut self, scan: &ScanView<'_>) {
        let key = (
            scan.angle_min_rad.to_bits(),
            scan.angle_increment_rad.to_bits(),
            scan.ranges_m.len(),
        );
        if key != self.key || self.table.len() != key.2 {
            self.key = key;
            self.table.clear();
            self.table.resize(key.2, (f64::NAN, f64::NAN));
        }
    }

    /// (sin, cos) of beam `i`'s angle (after [`BeamDirections::prepare`] with the same scan).
    #[inline]
    fn sin_cos(&mut self, scan: &ScanView<'_>, i: usize) -> (f64, f64) {
        let e = &mut self.table[i];
        if e.0.is_nan() {
            *e = (scan.angle_min_rad + i as f64 * scan.angle_increment_rad).sin_cos();
        }
        *e
    }
}

/// Checks a scan's fields (see [`ScanError`]).
pub fn validate_scan(scan: &ScanView<'_>) -> Result<(), ScanError> {
    let n = scan.ranges_m.len();
    if !scan.angle_min_rad.is_finite() {
        return Err(ScanError::NotFinite {
            field: "angle_min",
            value: scan.angle_min_rad,
        });
    }
    if !scan.angle_increment_rad.is_finite() {
        return Err(ScanError::NotFinite {
            field: "angle_increment",
            value: scan.angle_increment_rad,
        });
    }
    if scan.angle_increment_rad <= 0.0 {
        return Err(ScanError::BadIncrement(scan.angle_increment_rad));
    }
    for (field, v) in [
        ("range_min", scan.range_min_m),
        ("range_max", scan.range_max_m),
    ] {
        if !v.is_finite() {
            return Err(ScanError::NotFinite {
                field,
                value: v as f64,
            });
        }
    }
    if !(scan.range_min_m >= 0.0 && scan.range_min_m < scan.range_max_m) {
        return Err(ScanError::BadRangeLimits {
            min: scan.range_min_m as f64,
            max: scan.range_max_m as f64,
        });
    }
    if n == 0 {
        return Err(ScanError::Empty);
    }
    let span = n as f64 * scan.angle_increment_rad;
    if span > TAU + 2.0 * scan.angle_increment_rad {
        return Err(ScanError::TooWide {
            beams: n,
            span_rad: span,
        });
    }
    if let Some(i) = scan.intensities
        && i.len() != n
    {
        return Err(ScanError::IntensitiesLength {
            ranges: n,
            intensities: i.len(),
        });
    }
    Ok(())
}

impl LidarPipeline {
    /// A pipeline for `config`. An out-of-range config is reported by every `process` call.
    pub fn new(config: &Config) -> Self {
        LidarPipeline {
            config: config.clone(),
            config_error: config.validate("").err(),
            mount: config.lidar.mount(),
            median: MedianFilter::default(),
            beam_dirs: BeamDirections::default(),
            dpc: DensityPeaks::default(),
            roi: Vec::new(),
            roi_beams: Vec::new(),
            hull_scratch: Vec::new(),
            member_points: Vec::new(),
            member_start: Vec::new(),
            member_fill: Vec::new(),
            inflated: Vec::new(),
            spare_obstacles: Vec::new(),
            histogram: PolarHistogram::default(),
            planner: Planner::default(),
            outcome: LidarOutcome::default(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The last outcome.
    pub fn outcome(&self) -> &LidarOutcome {
        &self.outcome
    }

    /// Forgets the planner's previous direction (e.g. after a mode change).
    pub fn reset(&mut self) {
        self.planner.reset();
    }

    /// The state this pipeline carries from scan to scan (the VFH+ previous direction), for the
    /// step controller's snapshot/restore.
    pub fn previous_direction_rad(&self) -> Option<f64> {
        self.planner.previous_direction_rad()
    }

    /// Restores the state read with [`LidarPipeline::previous_direction_rad`].
    pub fn set_previous_direction_rad(&mut self, previous_rad: Option<f64>) {
        self.planner.set_previous_direction_rad(previous_rad);
    }

    /// Runs the whole LiDAR pipeline on one scan.
    pub fn process(
        &mut self,
        scan: &ScanView<'_>,
        req: &PlannerRequest,
    ) -> Result<&LidarOutcome, ScanError> {
        if let Some(e) = &self.config_error {
            return Err(ScanError::Config(e.clone()));
        }
        validate_scan(scan)?;
        for (field, value) in [
            ("target_rad", req.target_rad),
            ("rotation_since_last_rad", req.rotation_since_last_rad),
        ] {
            if !value.is_finite() {
                return Err(ScanError::NotFinite { field, value });
            }
        }
        let cfg = &self.config;
        let out = &mut self.outcome;

        // Eq. (5).
        self.median.apply(
            scan,
            cfg.lidar.median_half_window,
            &mut out.filtered_ranges_m,
        );

        // Eq. (2)-(3), and the region of interest for clustering.
        out.points.clear();
        out.point_beams.clear();
        self.roi.clear();
        self.roi_beams.clear();
        let roi_m = cfg.cluster.roi_radius_m;
        // The filter keeps valid beams valid and invalid ones invalid, so its list of valid
        // beams is the list of points.
        self.beam_dirs.prepare(scan);
        for &beam in self.median.valid_beams() {
            let i = beam as usize;
            let r = out.filtered_ranges_m[i];
            let dir = self.beam_dirs.sin_cos(scan, i);
            // Eq. (2) with the beam's cached sin/cos, then Eq. (3).
            let p = lidar_to_robot(&self.mount, &polar_to_lidar_sin_cos(r as f64, dir));
            out.points.push(p);
            out.point_beams.push(i as u32);
            if r as f64 <= roi_m {
                self.roi.push(p);
                self.roi_beams.push(i as u32);
            }
        }
        out.roi_points = self.roi.len();

        // Eq. (9)-(11).
        let res = self.dpc.run(&self.roi, &cfg.cluster);
        out.dc_m = res.dc_m;

        // §3.2: hull, diameter, danger circle per cluster.
        let clusters = res.centres.len();
        // Obstacles beyond this scan's count go to a spare pool instead of being dropped, so a
        // cluster count that goes down and up again reuses their member and hull buffers.
        while out.obstacles.len() > clusters {
            let spare = out.obstacles.pop().unwrap_or_default();
            self.spare_obstacles.push(spare);
        }
        while out.obstacles.len() < clusters {
            out.obstacles
                .push(self.spare_obstacles.pop().unwrap_or_default());
        }
        // Members of every cluster in one pass over the labels (ascending scan index within
        // each), their points grouped by label in `member_points` (a counting sort).
        self.member_start.clear();
        self.member_start.resize(clusters + 1, 0);
        for ob in out.obstacles.iter_mut() {
            ob.members.clear();
        }
        // Labels are `0..clusters` by construction; the bound only keeps indexing panic-free.
        for (k, l) in res.labels.iter().enumerate() {
            if let Some(l) = *l
                && (l as usize) < clusters
            {
                out.obstacles[l as usize].members.push(self.roi_beams[k]);
                self.member_start[l as usize + 1] += 1;
            }
        }
        for l in 0..clusters {
            self.member_start[l + 1] += self.member_start[l];
        }
        self.member_points.clear();
        self.member_points
            .resize(self.member_start[clusters], Point2::origin());
        self.member_fill.clear();
        self.member_fill
            .extend_from_slice(&self.member_start[..clusters]);
        for (k, l) in res.labels.iter().enumerate() {
            if let Some(l) = *l
                && (l as usize) < clusters
            {
                let slot = &mut self.member_fill[l as usize];
                self.member_points[*slot] = self.roi[k];
                *slot += 1;
            }
        }
        for (label, ob) in out.obstacles.iter_mut().enumerate() {
            ob.label = label as u32;
            ob.point_count = ob.members.len();
            ob.peak = self.roi[res.centres[label] as usize];
            let members =
                &self.member_points[self.member_start[label]..self.member_start[label + 1]];
            graham_scan_into(members, &mut self.hull_scratch, &mut ob.hull);
            // A cluster has >= min_points >= 1 members, so the hull is never empty.
            let d = rotating_calipers_diameter(&ob.hull).unwrap_or(crate::geometry::Diameter {
                length_m: 0.0,
                a: ob.peak,
                b: ob.peak,
            });
            let circle = danger_circle(&ob.hull, &d);
            ob.center = circle.center;
            ob.danger_radius_m = circle.radius_m;
            ob.diameter_m = circle.diameter_m;
        }

        // §3.3.1: inflate, histogram, intervals, direction, speed.
        self.inflated.clear();
        for ob in &out.obstacles {
            let c = crate::geometry::DangerCircle {
                center: ob.center,
                radius_m: ob.danger_radius_m,
                diameter_m: ob.diameter_m,
            };
            self.inflated.push(inflate(
                &c,
                cfg.control.robot_width_m,
                cfg.planner.safety_margin_m,
            ));
        }
        self.histogram.build(&cfg.planner, &self.inflated);
        let plan = self.planner.plan_step(
            &cfg.planner,
            &self.histogram,
            &self.inflated,
            req.target_rad,
            req.rotation_since_last_rad,
            cfg.control.cruise_speed_mps,
        );
        out.histogram.clear();
        out.histogram.extend_from_slice(&self.histogram.sectors);
        out.intervals.clear();
        out.intervals.extend_from_slice(&plan.intervals);
        out.creeping = plan.creeping;
        out.direction_rad = plan.direction_rad;
        out.turn_in_place = plan.turn_in_place;
        out.speed_mps = plan.speed_mps;
        out.nearest_ahead_m = plan.nearest_ahead_m;
        Ok(&self.outcome)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lidar::synthetic::{scan_circles, six_tubes, tree_rows};

    #[test]
    fn six_tubes_give_six_twenty_centimetre_circles() {
        let mut world = six_tubes();
        world.extend(tree_rows());
        let scan = scan_circles(Point2::origin(), 0.0, &world, 3200, 0.003, 0.002, 11);
        let mut p = LidarPipeline::new(&Config::default());
        let out = p.process(&scan.view(), &PlannerRequest::default()).unwrap();
        assert_eq!(out.obstacles.len(), 6, "{:#?}", out.obstacles);
        for tube in six_tubes() {
            let ob = out
                .obstacles
                .iter()
                .find(|o| (o.center - tube.center).norm() < 0.05)
                .unwrap_or_else(|| {
                    panic!("no obstacle at {:?}: {:#?}", tube.center, out.obstacles)
                });
            // The chord of the visible arc: a little under 20 cm, since the grazing beams at the
            // tube's edges are the first to fall to noise and the median filter. Its midpoint
            // sits 3-4 cm in front of the tube's axis for the same reason.
            assert!((ob.diameter_m - 0.20).abs() < 0.02, "{ob:?}");
            assert!((2.0 * ob.danger_radius_m - 0.20).abs() < 0.03, "{ob:?}");
            assert!(ob.point_count >= 20);
        }
        // The two nearest tubes, inflated by 0.225 + 0.10 m, hide everything within ±30° up to
        // the 1.5 m look-ahead: (1.2, 0.35) spans about −3°..36°, (1.6, −0.45) about −30°..−1°.
        // So the robot must turn on the spot towards a clear direction.
        let direction = out.direction_rad.unwrap();
        assert!(!out.creeping);
        assert!(out.turn_in_place && out.speed_mps == 0.0, "{direction}");
        assert!(out.intervals.iter().any(|iv| iv.contains(direction)));
        let cfg = Config::default();
        for ob in &out.obstacles {
            let inflated = InflatedObstacle {
                center: ob.center,
                radius_m: ob.danger_radius_m
                    + 0.5 * cfg.control.robot_width_m
                    + cfg.planner.safety_margin_m,
            };
            assert!(
                inflated
                    .ray_clearance(direction)
                    .is_none_or(|l| l > cfg.planner.lookahead_m)
            );
        }
        // Straight ahead, the nearest inflated obstacle is the (1.2, 0.35) tube's.
        assert!(out.nearest_ahead_m.unwrap() < 1.0);
    }

    #[test]
    fn mounting_pose_moves_points_into_the_robot_frame() {
        // LiDAR 0.2 m ahead of the robot centre, turned 90° left (Eq. 3). The robot stands at the
        // world origin heading +x, so robot frame = world frame and the tubes must come out where
        // they stand.
        let mut cfg = Config::default();
        cfg.lidar.pose_x_m = 0.2;
        cfg.lidar.pose_y_m = 0.0;
        cfg.lidar.pose_yaw_rad = std::f64::consts::FRAC_PI_2;
        let tubes = &six_tubes()[..3];
        let scan = scan_circles(
            Point2::new(0.2, 0.0),
            std::f64::consts::FRAC_PI_2,
            tubes,
            3200,
            0.0,
            0.0,
            1,
        );
        let mut p = LidarPipeline::new(&cfg);
        let out = p.process(&scan.view(), &PlannerRequest::default()).unwrap();
        assert_eq!(out.obstacles.len(), 3);
        for t in tubes {
            assert!(
                out.obstacles
                    .iter()
                    .any(|o| (o.center - t.center).norm() < 0.05),
                "{:?}",
                t.center
            );
        }
    }

    #[test]
    fn bad_scans_name_their_field() {
        let mut p = LidarPipeline::new(&Config::default());
        let ranges = [1.0f32; 10];
        let good = ScanView {
            stamp_us: 0,
            angle_min_rad: 0.0,
            angle_increment_rad: 0.01,
            range_min_m: 0.1,
            range_max_m: 10.0,
            ranges_m: &ranges,
            intensities: None,
        };
        let req = PlannerRequest::default();
        assert!(p.process(&good, &req).is_ok());
        let e = p
            .process(
                &ScanView {
                    angle_increment_rad: -0.01,
                    ..good
                },
                &req,
            )
            .unwrap_err();
        assert!(e.to_string().contains("`angle_increment`"), "{e}");
        let e = p
            .process(
                &ScanView {
                    angle_min_rad: f64::NAN,
                    ..good
                },
                &req,
            )
            .unwrap_err();
        assert!(e.to_string().contains("`angle_min`"), "{e}");
        let short = [1.0f32; 3];
        let e = p
            .process(
                &ScanView {
                    intensities: Some(&short),
                    ..good
                },
                &req,
            )
            .unwrap_err();
        assert!(e.to_string().contains("`intensities`"), "{e}");
        let e = p
            .process(
                &ScanView {
                    ranges_m: &[],
                    ..good
                },
                &req,
            )
            .unwrap_err();
        assert_eq!(e, ScanError::Empty);
        let e = p
            .process(
                &ScanView {
                    angle_increment_rad: 1.0,
                    ..good
                },
                &req,
            )
            .unwrap_err();
        assert!(matches!(e, ScanError::TooWide { .. }));
        let mut bad = Config::default();
        bad.planner.sector_deg = 7.0;
        let mut q = LidarPipeline::new(&bad);
        let e = q.process(&good, &req).unwrap_err();
        assert!(e.to_string().contains("planner.sector_deg"), "{e}");
    }

    /// The cached beam directions give the points `polar_to_lidar` gives, also when the scan
    /// geometry changes from scan to scan.
    #[test]
    fn points_equal_eq2_and_eq3_per_beam_across_geometries() {
        use crate::lidar::frames::polar_to_lidar;
        let mut p = LidarPipeline::new(&Config::default());
        let mount = Config::default().lidar.mount();
        for (beams, heading) in [(3200, 0.0), (3200, 0.4), (1000, 0.4), (3200, 0.0)] {
            let scan = scan_circles(
                Point2::origin(),
                heading,
                &six_tubes(),
                beams,
                0.003,
                0.01,
                5,
            );
            let mut shifted = scan.clone();
            shifted.angle_min_rad += heading;
            for s in [&scan, &shifted] {
                let v = s.view();
                let out = p.process(&v, &PlannerRequest::default()).unwrap();
                assert!(!out.points.is_empty());
                for (pt, &b) in out.points.iter().zip(&out.point_beams) {
                    let angle = v.angle_min_rad + b as f64 * v.angle_increment_rad;
                    let r = out.filtered_ranges_m[b as usize] as f64;
                    assert_eq!(*pt, lidar_to_robot(&mount, &polar_to_lidar(r, angle)));
                }
                let n_valid = v.ranges_m.iter().filter(|&&r| v.is_valid_range(r)).count();
                assert_eq!(out.points.len(), n_valid);
            }
        }
    }

    #[test]
    fn same_input_same_output_bits() {
        let scan = scan_circles(Point2::origin(), 0.3, &six_tubes(), 3200, 0.003, 0.01, 5);
        let mut a = LidarPipeline::new(&Config::default());
        let mut b = LidarPipeline::new(&Config::default());
        let oa = a
            .process(&scan.view(), &PlannerRequest::default())
            .unwrap()
            .clone();
        // b sees another scan first: buffers are reused, results must not depend on it.
        let other = scan_circles(
            Point2::new(0.5, 0.2),
            1.0,
            &six_tubes(),
            1000,
            0.01,
            0.05,
            9,
        );
        b.process(&other.view(), &PlannerRequest::default())
            .unwrap();
        b.reset();
        let ob = b.process(&scan.view(), &PlannerRequest::default()).unwrap();
        assert_eq!(&oa, ob);
    }
}
