//! The scenario document, field by field. Every table has defaults, so a scenario only writes
//! what differs; unknown keys are rejected by name.

use crate::plant::camera::CameraParams;
use crate::plant::lidar::LidarParams;
use crate::plant::robot::RobotParams;
use crate::plant::track::TrackPiece;
use serde::{Deserialize, Serialize};

/// A whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Short name (reports, file names).
    pub name: String,
    /// One line on what the scenario tests.
    pub description: String,
    /// Where in the paper the experiment comes from (free text).
    pub paper_section: String,
    /// Simulated time limit per run (s); a run that has not reached the goal by then fails.
    pub duration_s: f64,
    /// Control period (s): the paper samples at 10 per second (Table 4).
    pub period_s: f64,
    /// Seed of every noise stream (wheel slip, LiDAR, camera). `agrinav sim --seed` overrides it.
    pub seed: u64,
    /// One run per speed (m/s): the cruise speed the controller is configured with.
    pub speeds_mps: Vec<f64>,
    /// Where the robot starts, relative to the start of the track.
    pub start: StartSpec,
    /// The guide track.
    pub track: TrackSpec,
    /// Ground appearance.
    pub ground: GroundSpec,
    /// Placed obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// Orchard tree rows (trunks are obstacles; canopies cast shadows).
    pub tree_rows: Vec<TreeRowSpec>,
    /// Extra ground shadows.
    pub shadows: Vec<ShadowSpec>,
    /// Lighting: sun direction for canopy shadows, brightness changes over time.
    pub lighting: LightingSpec,
    /// Sensor faults over time.
    pub faults: Vec<FaultSpec>,
    /// The robot.
    pub robot: RobotParams,
    /// The LiDAR.
    pub lidar: LidarParams,
    /// The camera.
    pub camera: CameraParams,
    /// Where the run ends.
    pub goal: GoalSpec,
    /// How the metrics are taken.
    pub metrics: MetricsSpec,
    /// What a run must achieve to pass.
    pub criteria: Criteria,
    /// The paper's reported figures for this experiment (printed beside ours).
    pub paper: PaperFigures,
    /// Controller configuration for this scenario: any part of the controller's TOML config
    /// (`agrinav config --print-default`); missing keys take the controller's defaults.
    pub controller: toml::Table,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "custom".into(),
            description: String::new(),
            paper_section: String::new(),
            duration_s: 60.0,
            period_s: 0.1,
            seed: 1,
            speeds_mps: vec![0.25],
            start: StartSpec::default(),
            track: TrackSpec::default(),
            ground: GroundSpec::default(),
            obstacles: Vec::new(),
            tree_rows: Vec::new(),
            shadows: Vec::new(),
            lighting: LightingSpec::default(),
            faults: Vec::new(),
            robot: RobotParams::default(),
            lidar: LidarParams::default(),
            camera: CameraParams::default(),
            goal: GoalSpec::default(),
            metrics: MetricsSpec::default(),
            criteria: Criteria::default(),
            paper: PaperFigures::default(),
            controller: toml::Table::new(),
        }
    }
}

/// Start pose relative to the track start.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StartSpec {
    /// Distance along the track where the robot starts (m).
    pub station_m: f64,
    /// Offset to the left of the centre line (m; negative = right).
    pub left_offset_m: f64,
    /// Heading relative to the track direction (degrees, CCW).
    pub heading_offset_deg: f64,
}

/// The guide track: either `points` or `start` + `pieces`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackSpec {
    /// Tape width (m); Table 4: 0.35 m.
    pub width_m: f64,
    /// Tape colour (sRGB).
    pub rgb: [u8; 3],
    /// Centre-line vertices (m), when the track is a plain polyline.
    pub points: Vec<[f64; 2]>,
    /// Start of a piecewise track: x (m), y (m), heading (degrees).
    pub start: [f64; 3],
    /// Straight and arc pieces, e.g. `{ straight = { length_m = 1.5 } }`,
    /// `{ arc = { radius_m = 1.0, angle_deg = -45 } }` (negative = right turn).
    pub pieces: Vec<TrackPiece>,
}

impl Default for TrackSpec {
    fn default() -> Self {
        TrackSpec {
            width_m: 0.35,
            rgb: [40, 90, 200],
            points: Vec::new(),
            start: [0.0; 3],
            pieces: Vec::new(),
        }
    }
}

/// Ground appearance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundSpec {
    /// Mean soil colour (sRGB).
    pub rgb: [u8; 3],
    /// Relative brightness variation of the texture (0 = flat).
    pub texture_contrast: f64,
    /// Texture cell size (m).
    pub texture_cell_m: f64,
}

impl Default for GroundSpec {
    fn default() -> Self {
        let g = crate::plant::world::Ground::default();
        GroundSpec {
            rgb: g.rgb,
            texture_contrast: g.texture_contrast,
            texture_cell_m: g.texture_cell_m,
        }
    }
}

/// One placed obstacle: `{ center = [x, y], diameter_m = 0.2 }` (a tube) or
/// `{ points = [[x, y], ...] }` (a convex block).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum ObstacleSpec {
    /// A vertical cylinder.
    Cylinder {
        /// Centre (m).
        center: [f64; 2],
        /// Diameter (m).
        diameter_m: f64,
    },
    /// The convex hull of the points.
    Polygon {
        /// Vertices (m).
        points: Vec<[f64; 2]>,
    },
}

/// A straight row of trees from `start` to `end`, one trunk every `spacing_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TreeRowSpec {
    /// First trunk (m).
    pub start: [f64; 2],
    /// Direction and extent of the row (m); the last trunk is at or before it.
    pub end: [f64; 2],
    /// Distance between trunks (m).
    pub spacing_m: f64,
    /// Trunk diameter (m).
    pub trunk_diameter_m: f64,
    /// Canopy radius (m) of the shadow each tree casts; 0 = none.
    pub canopy_radius_m: f64,
}

impl Default for TreeRowSpec {
    fn default() -> Self {
        TreeRowSpec {
            start: [0.0; 2],
            end: [10.0, 0.0],
            spacing_m: 2.0,
            trunk_diameter_m: 0.15,
            canopy_radius_m: 0.8,
        }
    }
}

/// A ground shadow disc.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadowSpec {
    /// Centre (m).
    pub center: [f64; 2],
    /// Radius (m).
    pub radius_m: f64,
    /// Brightness multiplier inside (0..1).
    pub brightness: f64,
}

/// Lighting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightingSpec {
    /// Offset of each canopy shadow from its trunk (m): where the sun puts it.
    pub sun_offset_m: [f64; 2],
    /// Brightness multiplier inside canopy shadows (0..1; 1 = no shadows).
    pub shadow_brightness: f64,
    /// Global brightness gain over time (piecewise linear between points; 1 when empty). A gain
    /// of 4 or more saturates the image: a "blinding" light.
    pub changes: Vec<LightChange>,
}

impl Default for LightingSpec {
    fn default() -> Self {
        LightingSpec {
            sun_offset_m: [0.4, -0.3],
            shadow_brightness: 0.55,
            changes: Vec::new(),
        }
    }
}

/// One point of the brightness curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightChange {
    /// Time (s).
    pub at_s: f64,
    /// Brightness gain (1 = nominal).
    pub gain: f64,
}

/// Kinds of sensor fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The LiDAR delivers no scans.
    LidarOff,
    /// The LiDAR delivers scans with no returns (every range +∞).
    LidarBlind,
    /// The camera delivers no frames.
    CameraOff,
}

/// A sensor fault during `[start_s, end_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What fails.
    pub kind: FaultKind,
    /// From (s).
    pub start_s: f64,
    /// Until (s).
    pub end_s: f64,
}

/// Where a run ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalSpec {
    /// Station along the track (m) the robot's axle centre must pass; ≤ 0 counts back from the
    /// track's end. The default, −1.5 m, keeps tape in the camera's view (it looks ~1 m ahead)
    /// up to the goal, so the track does not "end" under the controller's eyes.
    pub station_m: f64,
    /// The goal only counts within this distance of the centre line (m).
    pub max_offset_m: f64,
}

impl Default for GoalSpec {
    fn default() -> Self {
        GoalSpec {
            station_m: -1.5,
            max_offset_m: 1.0,
        }
    }
}

/// How the metrics are taken.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsSpec {
    /// Wheel-speed spread on straights (Fig. 15) skips this distance after each curve, where
    /// the wheels are still settling (m).
    pub straight_settle_m: f64,
    /// ... and this distance after the start (m).
    pub start_settle_m: f64,
}

impl Default for MetricsSpec {
    fn default() -> Self {
        MetricsSpec {
            straight_settle_m: 0.3,
            start_settle_m: 0.3,
        }
    }
}

/// What a run must achieve. Every bound is optional; `completed` and `no_collision` are on by
/// default, because a run that hits something or never arrives fails whatever else it does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Criteria {
    /// The robot must reach the goal within `duration_s`.
    pub completed: bool,
    /// The footprint must never touch an obstacle.
    pub no_collision: bool,
    /// Smallest footprint-to-obstacle clearance allowed (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_clearance_m: Option<f64>,
    /// Allowed range of ΔS (cm), [left-most, right-most].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_dev_cm: Option<[f64; 2]>,
    /// Allowed range of Δψ (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_dev_deg: Option<[f64; 2]>,
    /// Largest |left − right| wheel speed on straights (r/min).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_rpm_spread_straight: Option<f64>,
    /// Largest time to goal (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_time_s: Option<f64>,
}

impl Default for Criteria {
    fn default() -> Self {
        Criteria {
            completed: true,
            no_collision: true,
            min_clearance_m: None,
            lateral_dev_cm: None,
            heading_dev_deg: None,
            wheel_rpm_spread_straight: None,
            max_time_s: None,
        }
    }
}

/// The paper's figures for this experiment, for the comparison table.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PaperFigures {
    /// ΔS range reported (cm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_dev_cm: Option<[f64; 2]>,
    /// Δψ range reported (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_dev_deg: Option<[f64; 2]>,
    /// Wheel-speed spread on straights (r/min).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_rpm_spread_straight: Option<f64>,
    /// Outcome in words ("all six obstacles passed").
    pub outcome: String,
}
