//! `agrinav inspect`: run one controller stage on a file and print what it computed, as JSON.
//!
//! `inspect scan FILE.json` runs the whole LiDAR pipeline on a scan written with the field names
//! of `sensor_msgs/LaserScan`; `inspect hull FILE.json` runs Graham scan and rotating calipers on a
//! point set (a small interface for the SciPy oracle tests).

use super::common::load_config;
use agrinav_controller::geometry::{graham_scan, rotating_calipers_diameter};
use agrinav_controller::lidar::ScanView;
use agrinav_controller::math::Point2;
use agrinav_controller::pipeline::lidar::{LidarPipeline, PlannerRequest};
use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// Arguments of `agrinav inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    #[command(subcommand)]
    what: InspectWhat,
}

/// What to inspect.
#[derive(clap::Subcommand)]
enum InspectWhat {
    /// Run the LiDAR pipeline on a scan (JSON with sensor_msgs/LaserScan field names).
    Scan(ScanArgs),
    /// Convex hull (Graham scan) and diameter (rotating calipers) of `{"points": [[x, y], ...]}`.
    Hull(HullArgs),
    /// Run the vision pipeline on a PNG or JPEG image.
    Image(super::inspect_image::ImageArgs),
}

/// Arguments of `agrinav inspect scan`.
#[derive(clap::Args)]
struct ScanArgs {
    /// The scan: `angle_min`, `angle_increment`, `range_min`, `range_max`, `ranges` (0 or null for
    /// no return), optional `intensities` and `angle_max`.
    file: PathBuf,
    /// Configuration file (TOML); defaults otherwise.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override a key, e.g. `--set cluster.dc_quantile=0.03` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Target direction of travel (rad, robot frame).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    target_rad: f64,
}

/// Arguments of `agrinav inspect hull`.
#[derive(clap::Args)]
struct HullArgs {
    /// `{"points": [[x, y], ...]}`.
    file: PathBuf,
}

/// Runs `agrinav inspect`.
pub fn run(a: InspectArgs) -> Result<std::process::ExitCode> {
    let doc = match a.what {
        InspectWhat::Scan(s) => inspect_scan(&s)?,
        InspectWhat::Hull(h) => inspect_hull(&h.file)?,
        InspectWhat::Image(i) => return super::inspect_image::run(i),
    };
    println!("{}", serde_json::to_string_pretty(&doc)?);
    Ok(std::process::ExitCode::SUCCESS)
}

/// Reads a JSON file, accepting the bare `NaN`, `Infinity` and `-Infinity` that Python's `json`
/// writes (they become strings here and are then rejected or treated as "no return" by field).
fn read_json(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&quote_non_finite(&text))
        .with_context(|| format!("{} is not JSON", path.display()))
}

fn quote_non_finite(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut escaped) = (false, false);
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        if c == '"' {
            in_string = true;
        }
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t));
        match token {
            Some(t) => {
                out.push('"');
                out.push_str(t);
                out.push('"');
                rest = &rest[t.len()..];
            }
            None => {
                out.push(c);
                rest = &rest[c.len_utf8()..];
            }
        }
    }
    out
}

/// A JSON number, or one of the non-finite spellings; `what` names the field in errors.
fn as_number(v: &Value, what: &str) -> Result<f64> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .with_context(|| format!("`{what}` is not a representable number")),
        Value::String(s) if s == "NaN" => Ok(f64::NAN),
        Value::String(s) if s == "Infinity" => Ok(f64::INFINITY),
        Value::String(s) if s == "-Infinity" => Ok(f64::NEG_INFINITY),
        other => bail!("`{what}` must be a number, got {other}"),
    }
}

fn field<'a>(obj: &'a Map<String, Value>, name: &str) -> Result<&'a Value> {
    obj.get(name)
        .with_context(|| format!("`{name}` is missing"))
}

/// A scan read from JSON, owned.
struct JsonScan {
    angle_min: f64,
    angle_increment: f64,
    range_min: f32,
    range_max: f32,
    ranges: Vec<f32>,
    intensities: Option<Vec<f32>>,
}

fn parse_scan(doc: &Value) -> Result<JsonScan> {
    let obj = doc
        .as_object()
        .context("the scan must be a JSON object with sensor_msgs/LaserScan fields")?;
    let angle_min = as_number(field(obj, "angle_min")?, "angle_min")?;
    let angle_increment = as_number(field(obj, "angle_increment")?, "angle_increment")?;
    let range_min = as_number(field(obj, "range_min")?, "range_min")? as f32;
    let range_max = as_number(field(obj, "range_max")?, "range_max")? as f32;
    let ranges = field(obj, "ranges")?
        .as_array()
        .context("`ranges` must be an array")?
        .iter()
        .enumerate()
        .map(|(i, v)| match v {
            Value::Null => Ok(0.0),
            v => Ok(as_number(v, &format!("ranges[{i}]"))? as f32),
        })
        .collect::<Result<Vec<f32>>>()?;
    let intensities = match obj.get("intensities") {
        None | Some(Value::Null) => None,
        Some(v) => {
            let a = v.as_array().context("`intensities` must be an array")?;
            let vals = a
                .iter()
                .enumerate()
                .map(|(i, v)| Ok(as_number(v, &format!("intensities[{i}]"))? as f32))
                .collect::<Result<Vec<f32>>>()?;
            // sensor_msgs/LaserScan allows an empty array for "no intensities".
            (!vals.is_empty()).then_some(vals)
        }
    };
    if let Some(v) = obj.get("angle_max") {
        let angle_max = as_number(v, "angle_max")?;
        if !angle_max.is_finite() {
            bail!("`angle_max` must be finite, got {angle_max}");
        }
        if angle_min.is_finite() && angle_increment.is_finite() && angle_increment > 0.0 {
            let implied = ((angle_max - angle_min) / angle_increment).round() + 1.0;
            if (implied - ranges.len() as f64).abs() > 1.0 {
                bail!(
                    "`ranges` has {} entries but `angle_min`..`angle_max` at `angle_increment` implies {implied}",
                    ranges.len()
                );
            }
        }
    }
    Ok(JsonScan {
        angle_min,
        angle_increment,
        range_min,
        range_max,
        ranges,
        intensities,
    })
}

fn xy(p: &Point2) -> Value {
    json!([p.x, p.y])
}

fn inspect_scan(a: &ScanArgs) -> Result<Value> {
    let cfg = load_config(a.config.as_deref(), &a.set)?;
    let doc = read_json(&a.file)?;
    let scan = parse_scan(&doc).with_context(|| format!("in scan {}", a.file.display()))?;
    let view = ScanView {
        stamp_us: 0,
        angle_min_rad: scan.angle_min,
        angle_increment_rad: scan.angle_increment,
        range_min_m: scan.range_min,
        range_max_m: scan.range_max,
        ranges_m: &scan.ranges,
        intensities: scan.intensities.as_deref(),
    };
    let mut pipeline = LidarPipeline::new(&cfg);
    let req = PlannerRequest {
        target_rad: a.target_rad,
        rotation_since_last_rad: 0.0,
    };
    let out = pipeline
        .process(&view, &req)
        .with_context(|| format!("in scan {}", a.file.display()))?;
    let filtered: Vec<Value> = out
        .filtered_ranges_m
        .iter()
        .map(|&r| {
            if view.is_valid_range(r) {
                json!(r as f64)
            } else {
                Value::Null
            }
        })
        .collect();
    let points: Vec<Value> = out
        .points
        .iter()
        .zip(&out.point_beams)
        .map(|(p, i)| json!({"index": i, "x": p.x, "y": p.y}))
        .collect();
    let clusters: Vec<Value> = out
        .obstacles
        .iter()
        .map(|o| {
            json!({
                "label": o.label,
                "members": o.members,
                "point_count": o.point_count,
                "center": xy(&o.center),
                "peak": xy(&o.peak),
                "hull": o.hull.iter().map(xy).collect::<Vec<_>>(),
                "diameter_m": o.diameter_m,
                "danger_radius_m": o.danger_radius_m,
            })
        })
        .collect();
    let histogram: Vec<Value> = out
        .histogram
        .iter()
        .map(|s| {
            json!({
                "center_rad": s.center_rad,
                "distance_m": s.distance_m,
                "h": u8::from(s.blocked),
                "clear": s.clear,
            })
        })
        .collect();
    let intervals: Vec<Value> = out
        .intervals
        .iter()
        .map(|iv| json!({"start_rad": iv.start_rad, "end_rad": iv.end_rad}))
        .collect();
    Ok(json!({
        "parameters": serde_json::to_value(&cfg)?,
        "filtered_ranges": filtered,
        "points": points,
        "d_c_m": out.dc_m,
        "roi_points": out.roi_points,
        "clusters": clusters,
        "histogram": histogram,
        "intervals": intervals,
        "creeping": out.creeping,
        "direction_rad": out.direction_rad,
        "turn_in_place": out.turn_in_place,
        "speed_mps": out.speed_mps,
        "nearest_ahead_m": out.nearest_ahead_m,
    }))
}

fn inspect_hull(path: &Path) -> Result<Value> {
    let doc = read_json(path)?;
    let pts = doc
        .get("points")
        .and_then(Value::as_array)
        .context("`points` must be an array of [x, y]")?
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let pair = v
                .as_array()
                .filter(|a| a.len() == 2)
                .with_context(|| format!("`points[{i}]` must be [x, y]"))?;
            let x = as_number(&pair[0], &format!("points[{i}][0]"))?;
            let y = as_number(&pair[1], &format!("points[{i}][1]"))?;
            if !(x.is_finite() && y.is_finite()) {
                bail!("`points[{i}]` must be finite");
            }
            Ok(Point2::new(x, y))
        })
        .collect::<Result<Vec<_>>>()?;
    let hull = graham_scan(&pts);
    let d = rotating_calipers_diameter(&hull);
    Ok(json!({
        "hull": hull.iter().map(xy).collect::<Vec<_>>(),
        "diameter_m": d.map(|d| d.length_m),
        "pair": d.map(|d| vec![xy(&d.a), xy(&d.b)]),
    }))
}

#[cfg(test)]
mod tests {
    use super::quote_non_finite;

    #[test]
    fn non_finite_tokens_are_quoted_outside_strings() {
        assert_eq!(
            quote_non_finite(r#"{"a": NaN, "b": [-Infinity, Infinity], "c": "NaN \" NaN"}"#),
            r#"{"a": "NaN", "b": ["-Infinity", "Infinity"], "c": "NaN \" NaN"}"#
        );
    }
}
