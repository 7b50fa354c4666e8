//! One rotation of nodes → [`Scan`], exactly as rplidar_ros (`src/node.cpp`, ROS 1 master)
//! fills `sensor_msgs/LaserScan` (algorithms.md §1.6), so that a scan read from the serial port
//! here and one received from rplidar_ros are the same `Scan`.
//!
//! Steps, each in rplidar_ros's arithmetic (`f32` where it uses `float`, `f64` where it uses
//! `M_PI`): `ascendScanData` (made-up angles for invalid nodes, sort by angle), then either angle
//! compensation (bin the valid nodes into `int(360·M)` slots, `M = ppc/360 + 1`) or the span from
//! the first to the last valid node, then `publish_scan`: θ_ROS = π − θ_raw, data reversed
//! (`inverted = false`), 0 mm → +∞, intensity = quality >> 2, `range_min = 0.15`.
//!
//! One departure: the SDK sorts with `std::sort`, which leaves nodes of equal angle in an
//! unspecified order; here the sort is stable (arrival order), which only matters when two nodes
//! share an angle to 1/182° and their distances differ.

use super::node::Node;
use agrinav_controller::lidar::Scan;
use std::f64::consts::PI;
use thiserror::Error;

/// Why a rotation could not become a scan.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ScanBuildError {
    /// No nodes at all.
    #[error("empty rotation")]
    Empty,
    /// Without angle compensation, a rotation with fewer than two valid nodes has no span
    /// (rplidar_ros would publish a NaN angle increment).
    #[error("rotation has {valid} valid node(s); at least 2 are needed without angle compensation")]
    NoSpan {
        /// Valid nodes in the rotation.
        valid: usize,
    },
}

/// rplidar_ros's parameters that shape the published scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserScanParams {
    /// µs per sample of the running scan mode (`LidarScanMode::us_per_sample`).
    pub us_per_sample: f32,
    /// `scan_frequency` parameter, Hz (10 for the S2 launch file).
    pub scan_frequency_hz: f32,
    /// `range_max`: the scan mode's max distance, m.
    pub max_distance_m: f32,
    /// `angle_compensate` (true in `rplidar_s2.launch`).
    pub angle_compensate: bool,
    /// `inverted` (false in `rplidar_s2.launch`).
    pub inverted: bool,
}

impl LaserScanParams {
    /// The S2 launch-file settings for a mode's sample duration and max distance.
    pub fn s2(us_per_sample: f32, max_distance_m: f32) -> Self {
        LaserScanParams {
            us_per_sample,
            scan_frequency_hz: 10.0,
            max_distance_m,
            angle_compensate: true,
            inverted: false,
        }
    }

    /// rplidar_ros's `angle_compensate_multiple` (a `float`), at least 1.
    pub fn compensate_multiple(&self) -> f32 {
        let points_per_circle =
            (1_000_000.0f32 / self.us_per_sample / self.scan_frequency_hz) as i32;
        let m = (f64::from(points_per_circle) / 360.0 + 1.0) as f32;
        if m < 1.0 { 1.0 } else { m }
    }

    /// Number of beams of an angle-compensated scan: `int(360 · M)`.
    pub fn compensated_count(&self) -> usize {
        (360.0f32 * self.compensate_multiple()) as i32 as usize
    }
}

/// Converts rotations into scans, reusing its buffers.
#[derive(Debug, Clone)]
pub struct LaserScanBuilder {
    params: LaserScanParams,
    work: Vec<Node>,
    bins: Vec<Node>,
}

impl LaserScanBuilder {
    /// A builder for these parameters.
    pub fn new(params: LaserScanParams) -> Self {
        LaserScanBuilder {
            params,
            work: Vec::new(),
            bins: Vec::new(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &LaserScanParams {
        &self.params
    }

    /// Fills `out` from one rotation (nodes in arrival order), with `stamp_us` as its stamp.
    pub fn build(
        &mut self,
        rotation: &[Node],
        stamp_us: i64,
        out: &mut Scan,
    ) -> Result<(), ScanBuildError> {
        if rotation.is_empty() {
            return Err(ScanBuildError::Empty);
        }
        self.work.clear();
        self.work.extend_from_slice(rotation);
        let p = self.params;
        if !ascend_scan_data(&mut self.work) {
            // All invalid: rplidar_ros publishes the nodes as they are over 0..359°.
            publish(&self.work, deg2rad(0.0), deg2rad(359.0), &p, stamp_us, out);
            return Ok(());
        }
        if p.angle_compensate {
            let mult = p.compensate_multiple();
            let count = p.compensated_count();
            self.bins.clear();
            self.bins.resize(count, Node::default());
            let mut offset = 0i32;
            for n in self.work.iter().filter(|n| n.dist_mm_q2 != 0) {
                let value = (n.angle_deg() * mult) as i32;
                if value - offset < 0 {
                    offset = value;
                }
                let mut j = 0i32;
                while (j as f32) < mult {
                    let idx = ((value - offset + j) as usize).min(count - 1);
                    self.bins[idx] = *n;
                    j += 1;
                }
            }
            publish(&self.bins, deg2rad(0.0), deg2rad(360.0), &p, stamp_us, out);
        } else {
            let first = self.work.iter().position(|n| n.dist_mm_q2 != 0);
            let last = self.work.iter().rposition(|n| n.dist_mm_q2 != 0);
            let (Some(a), Some(b)) = (first, last) else {
                return Err(ScanBuildError::NoSpan { valid: 0 });
            };
            if a == b {
                return Err(ScanBuildError::NoSpan { valid: 1 });
            }
            let amin = deg2rad(self.work[a].angle_deg());
            let amax = deg2rad(self.work[b].angle_deg());
            publish(&self.work[a..=b], amin, amax, &p, stamp_us, out);
        }
        Ok(())
    }
}

/// `DEG2RAD(x) = x * M_PI / 180.` passed to a `float` parameter.
fn deg2rad(deg: f32) -> f32 {
    (f64::from(deg) * PI / 180.0) as f32
}

/// The SDK's `ascendScanData_`: gives invalid nodes at the head and tail an angle one nominal
/// step (360°/count) from their valid neighbour, the others `front + i · step`, then sorts by
/// angle. Returns false when every node is invalid (the SDK's `OPERATION_FAIL`).
fn ascend_scan_data(nodes: &mut [Node]) -> bool {
    let count = nodes.len();
    let inc = 360.0f32 / count as f32;
    let Some(first_valid) = nodes.iter().position(|n| n.dist_mm_q2 != 0) else {
        return false;
    };
    for i in (0..first_valid).rev() {
        let mut expect = nodes[i + 1].angle_deg() - inc;
        if expect < 0.0 {
            expect = 0.0;
        }
        nodes[i].set_angle_deg(expect);
    }
    if let Some(last_valid) = nodes.iter().rposition(|n| n.dist_mm_q2 != 0) {
        for i in last_valid + 1..count {
            let mut expect = nodes[i - 1].angle_deg() + inc;
            if expect > 360.0 {
                expect -= 360.0;
            }
            nodes[i].set_angle_deg(expect);
        }
    }
    let front = nodes[0].angle_deg();
    for (i, n) in nodes.iter_mut().enumerate().skip(1) {
        if n.dist_mm_q2 == 0 {
            let mut expect = front + i as f32 * inc;
            if expect > 360.0 {
                expect -= 360.0;
            }
            n.set_angle_deg(expect);
        }
    }
    // q14 → degrees is strictly monotonic (exact in f32), so sorting by the integer is sorting by
    // the SDK's float angle.
    nodes.sort_by_key(|n| n.angle_z_q14);
    true
}

/// rplidar_ros's `publish_scan` (`inverted` and `range_max` from the parameters).
fn publish(
    nodes: &[Node],
    angle_min: f32,
    angle_max: f32,
    p: &LaserScanParams,
    stamp_us: i64,
    out: &mut Scan,
) {
    let n = nodes.len();
    let reversed = angle_max > angle_min;
    let (amin, amax) = if reversed {
        (
            (PI - f64::from(angle_max)) as f32,
            (PI - f64::from(angle_min)) as f32,
        )
    } else {
        (
            (PI - f64::from(angle_min)) as f32,
            (PI - f64::from(angle_max)) as f32,
        )
    };
    let inc = ((f64::from(amax) - f64::from(amin)) / (n as f64 - 1.0)) as f32;
    out.stamp_us = stamp_us;
    out.angle_min_rad = f64::from(amin);
    out.angle_increment_rad = f64::from(inc);
    out.range_min_m = 0.15;
    out.range_max_m = p.max_distance_m;
    out.ranges_m.clear();
    out.ranges_m.resize(n, 0.0);
    out.intensities.clear();
    out.intensities.resize(n, 0.0);
    let reverse_data = (!p.inverted && reversed) || (p.inverted && !reversed);
    for (i, node) in nodes.iter().enumerate() {
        let v = node.dist_mm_q2 as f32 / 4.0 / 1000.0;
        let r = if v == 0.0 { f32::INFINITY } else { v };
        let k = if reverse_data { n - 1 - i } else { i };
        out.ranges_m[k] = r;
        out.intensities[k] = f32::from(node.quality >> 2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(deg: f64, dist_mm: u32) -> Node {
        Node::from_q6((deg * 64.0) as u32, dist_mm * 4, 188, false)
    }

    #[test]
    fn s2_dense_boost_gives_3560_beams() {
        // algorithms.md §1.7: 3560, not 3600, for 31.25 µs/sample at 10 Hz.
        let p = LaserScanParams::s2(31.25, 30.0);
        assert_eq!(p.compensated_count(), 3560);
    }

    #[test]
    fn a_point_at_raw_90_degrees_lands_at_ros_90_degrees() {
        // θ_ROS = π − θ_raw: raw 90° (clockwise, to the right seen from above... lidar frame)
        // maps to +90°; raw 0° maps to ±180°.
        let mut rot: Vec<Node> = (0..3200)
            .map(|k| node(k as f64 * 360.0 / 3200.0, 0))
            .collect();
        rot[800] = node(90.0, 2000);
        rot[0] = node(0.0, 1000);
        let mut b = LaserScanBuilder::new(LaserScanParams::s2(31.25, 30.0));
        let mut s = Scan::default();
        b.build(&rot, 42, &mut s).unwrap();
        assert_eq!(s.ranges_m.len(), 3560);
        assert_eq!(s.stamp_us, 42);
        assert_eq!(s.range_min_m, 0.15);
        let beams: Vec<(f64, f32)> = s
            .ranges_m
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite())
            .map(|(i, r)| (s.angle_min_rad + i as f64 * s.angle_increment_rad, *r))
            .collect();
        assert!(
            beams
                .iter()
                .any(|&(a, r)| (a - PI / 2.0).abs() < 0.01 && r == 2.0),
            "{beams:?}"
        );
        assert!(
            beams
                .iter()
                .any(|&(a, r)| (a.abs() - PI).abs() < 0.01 && r == 1.0),
            "{beams:?}"
        );
        assert!(s.ranges_m.iter().filter(|r| r.is_finite()).count() >= 20);
        assert_eq!(
            s.intensities[s.ranges_m.iter().position(|r| r.is_finite()).unwrap()],
            47.0
        );
        // The published span is −π..π as rplidar_ros's float arithmetic gives it.
        assert!((s.angle_min_rad + PI).abs() < 1e-6);
        assert!(s.angle_increment_rad > 0.0);
    }

    #[test]
    fn without_compensation_the_span_is_first_to_last_valid() {
        let rot = vec![
            node(10.0, 0),
            node(20.0, 1000),
            node(30.0, 0),
            node(40.0, 3000),
            node(50.0, 0),
        ];
        let mut b = LaserScanBuilder::new(LaserScanParams {
            angle_compensate: false,
            ..LaserScanParams::s2(31.25, 30.0)
        });
        let mut s = Scan::default();
        b.build(&rot, 0, &mut s).unwrap();
        // ascendScanData moves the invalid middle node to front + 2·(360°/5) = 144°, past the
        // last valid node, so only the two valid nodes remain in the span.
        assert_eq!(s.ranges_m.len(), 2);
        // angle_min = π − 40°, reversed data: ranges[0] is the 40° node.
        assert!((s.angle_min_rad - (PI - 40f64.to_radians())).abs() < 2e-4);
        assert!((s.angle_increment_rad - 20f64.to_radians()).abs() < 2e-4);
        assert_eq!(s.ranges_m, [3.0, 1.0]);
        assert!(matches!(
            b.build(&[node(1.0, 5)], 0, &mut s),
            Err(ScanBuildError::NoSpan { valid: 1 })
        ));
    }

    #[test]
    fn all_invalid_rotation_is_published_as_is() {
        let rot = vec![node(1.0, 0); 10];
        let mut b = LaserScanBuilder::new(LaserScanParams::s2(31.25, 30.0));
        let mut s = Scan::default();
        b.build(&rot, 0, &mut s).unwrap();
        assert_eq!(s.ranges_m.len(), 10);
        assert!(s.ranges_m.iter().all(|r| r.is_infinite()));
        assert!(matches!(
            b.build(&[], 0, &mut s),
            Err(ScanBuildError::Empty)
        ));
    }
}
