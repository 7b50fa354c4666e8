//! Scenario files: one TOML document describes a whole experiment — world, guide track,
//! obstacles, orchard rows, robot, sensors, lighting, faults, speeds, duration, seed and the pass
//! criteria — and the paper's figures to print beside ours. The paper's experiments ship embedded
//! in the binary ([`BUILTIN`]); a user's own file is read the same way ([`Scenario::from_toml_str`]).
//! The format is documented field by field below and in `scenarios/README.md`.

mod format;

pub use format::*;

use crate::plant::track::{Track, TrackError};
use crate::plant::world::{Ground, Obstacle, ObstacleError, ObstacleKind, Shadow, World};

/// The scenarios shipped with agrinav: name and TOML text (`scenarios/*.toml`).
pub const BUILTIN: &[(&str, &str)] = &[
    ("track", include_str!("../../../scenarios/track.toml")),
    (
        "six-obstacles",
        include_str!("../../../scenarios/six-obstacles.toml"),
    ),
    ("orchard", include_str!("../../../scenarios/orchard.toml")),
];

/// The scenarios `agrinav sim` runs when given none: the paper's two experiments.
pub const PAPER_EXPERIMENTS: &[&str] = &["track", "six-obstacles"];

/// Why a scenario cannot be used. Messages name the field or the file position.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// TOML syntax error or a field that does not fit the format (unknown key, wrong type).
    #[error("scenario: {0}")]
    Parse(String),
    /// A value outside its allowed range.
    #[error("scenario: `{field}` {reason}")]
    Invalid {
        /// Dotted field path.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A malformed `key=value` override.
    #[error("scenario override `{0}`: {1}")]
    Override(String, String),
    /// The track cannot be built.
    #[error("scenario: track: {0}")]
    Track(#[from] TrackError),
    /// An obstacle cannot be built.
    #[error("scenario: obstacle: {0}")]
    Obstacle(#[from] ObstacleError),
    /// No built-in scenario of that name.
    #[error("no built-in scenario `{0}` (built-in: {1})")]
    UnknownBuiltin(String, String),
}

impl ScenarioError {
    fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ScenarioError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// The TOML text of the built-in scenario `name`.
pub fn builtin_text(name: &str) -> Result<&'static str, ScenarioError> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            ScenarioError::UnknownBuiltin(
                name.into(),
                BUILTIN
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        })
}

/// Sets `key` (dotted) to the TOML value `raw` (a bare word counts as a string) in `doc`,
/// creating intermediate tables. Whether the key exists in the format is checked when the
/// document is deserialised (unknown keys are rejected there, by name).
pub fn apply_override(doc: &mut toml::Table, ov: &str) -> Result<(), ScenarioError> {
    let (key, raw) = ov
        .split_once('=')
        .ok_or_else(|| ScenarioError::Override(ov.into(), "expected key=value".into()))?;
    let (key, raw) = (key.trim(), raw.trim());
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(ScenarioError::Override(ov.into(), "empty key".into()));
    }
    let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let parts: Vec<&str> = key.split('.').collect();
    let mut table = doc;
    for part in &parts[..parts.len() - 1] {
        let entry = table
            .entry((*part).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(ScenarioError::Override(
                    ov.into(),
                    format!("`{part}` is not a table"),
                ));
            }
        };
    }
    table.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

impl Scenario {
    /// Parses and validates a scenario document, after applying `key=value` overrides.
    pub fn from_toml_str<S: AsRef<str>>(
        text: &str,
        overrides: &[S],
    ) -> Result<Self, ScenarioError> {
        let mut doc: toml::Table =
            toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        for ov in overrides {
            apply_override(&mut doc, ov.as_ref())?;
        }
        let s: Scenario = doc
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Parse(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// The built-in scenario `name` with `overrides`.
    pub fn builtin<S: AsRef<str>>(name: &str, overrides: &[S]) -> Result<Self, ScenarioError> {
        Self::from_toml_str(builtin_text(name)?, overrides)
    }

    /// This scenario as a TOML document (what a user copies to start their own).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks ranges the types cannot express. Plant and sensor parameters are checked by their
    /// own `validate` (messages prefixed `robot.`, `lidar.`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let pos = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::invalid(
                    field,
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        };
        pos("duration_s", self.duration_s)?;
        pos("period_s", self.period_s)?;
        if self.duration_s / self.period_s > 1.0e7 {
            return Err(ScenarioError::invalid("duration_s", "more than 10^7 steps"));
        }
        if self.speeds_mps.is_empty() {
            return Err(ScenarioError::invalid(
                "speeds_mps",
                "needs at least one speed",
            ));
        }
        for (i, v) in self.speeds_mps.iter().enumerate() {
            pos(&format!("speeds_mps[{i}]"), *v)?;
        }
        pos("track.width_m", self.track.width_m)?;
        if self.track.points.is_empty() == self.track.pieces.is_empty() {
            return Err(ScenarioError::invalid(
                "track",
                "give exactly one of `points` or `pieces`",
            ));
        }
        for (i, r) in self.tree_rows.iter().enumerate() {
            pos(&format!("tree_rows[{i}].spacing_m"), r.spacing_m)?;
            pos(
                &format!("tree_rows[{i}].trunk_diameter_m"),
                r.trunk_diameter_m,
            )?;
            if !(r.canopy_radius_m.is_finite() && r.canopy_radius_m >= 0.0) {
                return Err(ScenarioError::invalid(
                    format!("tree_rows[{i}].canopy_radius_m"),
                    "must be finite and >= 0",
                ));
            }
            let len = (r.end[0] - r.start[0]).hypot(r.end[1] - r.start[1]);
            if !len.is_finite() || len / r.spacing_m > 10_000.0 {
                return Err(ScenarioError::invalid(
                    format!("tree_rows[{i}]"),
                    "row must be finite with at most 10000 trees",
                ));
            }
        }
        for (i, f) in self.faults.iter().enumerate() {
            if !(f.start_s.is_finite() && f.end_s.is_finite() && f.end_s > f.start_s) {
                return Err(ScenarioError::invalid(
                    format!("faults[{i}]"),
                    format!(
                        "needs finite start_s < end_s, got {}..{}",
                        f.start_s, f.end_s
                    ),
                ));
            }
        }
        for (i, c) in self.lighting.changes.iter().enumerate() {
            if !(c.at_s.is_finite() && c.gain.is_finite() && c.gain >= 0.0) {
                return Err(ScenarioError::invalid(
                    format!("lighting.changes[{i}]"),
                    "needs finite at_s and gain >= 0",
                ));
            }
            if i > 0 && c.at_s < self.lighting.changes[i - 1].at_s {
                return Err(ScenarioError::invalid(
                    format!("lighting.changes[{i}].at_s"),
                    "must not decrease",
                ));
            }
        }
        if !(self.lighting.shadow_brightness.is_finite()
            && (0.0..=1.0).contains(&self.lighting.shadow_brightness))
        {
            return Err(ScenarioError::invalid(
                "lighting.shadow_brightness",
                "must be in [0, 1]",
            ));
        }
        self.robot
            .validate()
            .map_err(|e| ScenarioError::invalid(format!("robot.{}", e.field), e.reason))?;
        self.lidar
            .validate()
            .map_err(|e| ScenarioError::invalid(format!("lidar.{}", e.field), e.reason))?;
        self.camera.validate()?;
        // Building the world checks the track and obstacle geometry.
        self.world()?;
        Ok(())
    }

    /// Builds the guide track.
    pub fn track(&self) -> Result<Track, ScenarioError> {
        let t = &self.track;
        let track = if t.points.is_empty() {
            let s = t.start;
            Track::from_pieces([s[0], s[1], s[2].to_radians()], &t.pieces, t.width_m, t.rgb)?
        } else {
            Track::from_points(&t.points, t.width_m, t.rgb)?
        };
        Ok(track)
    }

    /// Builds the world: track, obstacles, tree trunks and canopy shadows.
    pub fn world(&self) -> Result<World, ScenarioError> {
        let track = self.track()?;
        let mut obstacles = Vec::new();
        let mut shadows = Vec::new();
        for o in &self.obstacles {
            obstacles.push(match o {
                ObstacleSpec::Cylinder { center, diameter_m } => {
                    Obstacle::cylinder(ObstacleKind::Obstacle, *center, *diameter_m)?
                }
                ObstacleSpec::Polygon { points } => Obstacle::polygon(ObstacleKind::Block, points)?,
            });
        }
        let sun = self.lighting.sun_offset_m;
        for r in &self.tree_rows {
            let (dx, dy) = (r.end[0] - r.start[0], r.end[1] - r.start[1]);
            let len = dx.hypot(dy);
            let n = (len / r.spacing_m).floor() as usize + 1;
            for k in 0..n {
                let t = if len > 0.0 {
                    k as f64 * r.spacing_m / len
                } else {
                    0.0
                };
                let c = [r.start[0] + t * dx, r.start[1] + t * dy];
                obstacles.push(Obstacle::cylinder(
                    ObstacleKind::Trunk,
                    c,
                    r.trunk_diameter_m,
                )?);
                if r.canopy_radius_m > 0.0 && self.lighting.shadow_brightness < 1.0 {
                    shadows.push(Shadow {
                        center: [c[0] + sun[0], c[1] + sun[1]],
                        radius_m: r.canopy_radius_m,
                        brightness: self.lighting.shadow_brightness,
                    });
                }
            }
        }
        for s in &self.shadows {
            shadows.push(Shadow {
                center: s.center,
                radius_m: s.radius_m,
                brightness: s.brightness,
            });
        }
        Ok(World {
            track,
            obstacles,
            shadows,
            ground: Ground {
                rgb: self.ground.rgb,
                texture_contrast: self.ground.texture_contrast,
                texture_cell_m: self.ground.texture_cell_m,
            },
        })
    }

    /// The lighting gain at time `t_s`: piecewise linear through `lighting.changes`, constant
    /// before the first and after the last change, 1 with none.
    pub fn lighting_gain(&self, t_s: f64) -> f64 {
        let ch = &self.lighting.changes;
        match ch.iter().position(|c| c.at_s > t_s) {
            None => ch.last().map(|c| c.gain).unwrap_or(1.0),
            Some(0) => ch[0].gain,
            Some(i) => {
                let (a, b) = (&ch[i - 1], &ch[i]);
                let span = b.at_s - a.at_s;
                if span <= 0.0 {
                    b.gain
                } else {
                    a.gain + (b.gain - a.gain) * (t_s - a.at_s) / span
                }
            }
        }
    }

    /// True when a fault of `kind` is active at `t_s`.
    pub fn fault_active(&self, kind: FaultKind, t_s: f64) -> bool {
        self.faults
            .iter()
            .any(|f| f.kind == kind && t_s >= f.start_s && t_s < f.end_s)
    }

    /// The station (m along the track) the robot must reach to complete the run.
    pub fn goal_station_m(&self, track: &Track) -> f64 {
        if self.goal.station_m > 0.0 {
            self.goal.station_m.min(track.length_m())
        } else {
            (track.length_m() + self.goal.station_m).max(0.0)
        }
    }
}

#[cfg(test)]
mod tests;
