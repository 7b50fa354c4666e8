//! A planar LiDAR scan as the controller sees it.
//!
//! Conventions follow `sensor_msgs/LaserScan` as rplidar_ros fills it: angles counter-clockwise
//! in the LiDAR frame (REP-103: x forward, y left), beam `i` at `angle_min_rad + i *
//! angle_increment_rad`. A range that is 0, NaN, ±inf or outside `[range_min_m, range_max_m]` is
//! "no return". Producers (RPLIDAR driver, plant model, LCM/ROS adapters) convert into this once.

/// A borrowed scan: what the controller's pipeline and the C ABI take (no copy of the ranges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanView<'a> {
    /// Time the scan was taken, µs since the caller's epoch.
    pub stamp_us: i64,
    /// Angle of beam 0 (rad, CCW, LiDAR frame).
    pub angle_min_rad: f64,
    /// Angle between consecutive beams (rad, > 0).
    pub angle_increment_rad: f64,
    /// Smallest valid range (m).
    pub range_min_m: f32,
    /// Largest valid range (m).
    pub range_max_m: f32,
    /// Ranges (m), one per beam.
    pub ranges_m: &'a [f32],
    /// Optional intensities, one per beam when present.
    pub intensities: Option<&'a [f32]>,
}

/// An owned scan, produced by drivers and sensor models.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Time the scan was taken, µs since the caller's epoch.
    pub stamp_us: i64,
    /// Angle of beam 0 (rad, CCW, LiDAR frame).
    pub angle_min_rad: f64,
    /// Angle between consecutive beams (rad, > 0).
    pub angle_increment_rad: f64,
    /// Smallest valid range (m).
    pub range_min_m: f32,
    /// Largest valid range (m).
    pub range_max_m: f32,
    /// Ranges (m), one per beam; `f32::INFINITY` (or 0) for no return.
    pub ranges_m: Vec<f32>,
    /// Intensities, empty when the sensor gives none.
    pub intensities: Vec<f32>,
}

impl Scan {
    /// A borrowed view of this scan.
    pub fn view(&self) -> ScanView<'_> {
        ScanView {
            stamp_us: self.stamp_us,
            angle_min_rad: self.angle_min_rad,
            angle_increment_rad: self.angle_increment_rad,
            range_min_m: self.range_min_m,
            range_max_m: self.range_max_m,
            ranges_m: &self.ranges_m,
            intensities: if self.intensities.is_empty() {
                None
            } else {
                Some(&self.intensities)
            },
        }
    }
}

impl ScanView<'_> {
    /// True when `range_m` is a usable return for this scan: finite, > 0 and within
    /// `[range_min_m, range_max_m]`. Written without short-circuits (NaN fails every comparison,
    /// ±inf fails `< inf` or `> 0`) so loops over a whole scan vectorise.
    #[inline]
    pub fn is_valid_range(&self, range_m: f32) -> bool {
        (range_m > 0.0)
            & (range_m >= self.range_min_m)
            & (range_m <= self.range_max_m)
            & (range_m < f32::INFINITY)
    }
}
