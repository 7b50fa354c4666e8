//! Reports of simulation runs: figures like the paper's Fig. 14–17 and the table of our results
//! beside the paper's.

pub mod plot;

use crate::metrics::RunSummary;
use crate::plant::world::ObstacleKind;
use crate::scenario::PaperFigures;
use crate::sim::RunOutput;
use plot::{Figure, Item};
use std::fmt::Write as _;

const RED: [u8; 3] = [200, 30, 30];
const BLUE: [u8; 3] = [30, 70, 200];
const GREY: [u8; 3] = [150, 150, 150];
const PAPER: [u8; 3] = [20, 140, 60];

/// Fig. 14: the track, the obstacles, the controller's danger circles and the trajectory.
pub fn fig14_trajectory(run: &RunOutput) -> Figure {
    let s = &run.summary;
    let mut f = Figure::new(
        &format!(
            "{} at {} m/s: trajectory (Fig. 14)",
            s.scenario, s.speed_mps
        ),
        "x (m)",
        "y (m)",
    );
    f.equal_aspect = true;
    f.items.push(Item::Line {
        points: run.world.track.points().to_vec(),
        rgb: [170, 190, 235],
        width_px: 4.0,
        dashed: false,
        label: "guide track".into(),
    });
    for d in &run.danger {
        f.items.push(Item::Circle {
            center: d.center,
            radius: d.radius_m,
            fill: Some((GREY, 0.08)),
            stroke: None,
        });
    }
    for o in &run.world.obstacles {
        let fill = if o.kind == ObstacleKind::Trunk {
            [90, 60, 30]
        } else {
            [60, 60, 60]
        };
        f.items.push(Item::Circle {
            center: o.center,
            radius: o.bounding_radius_m,
            fill: Some((fill, 1.0)),
            stroke: None,
        });
    }
    f.items.push(Item::Line {
        points: run.trace.iter().map(|p| [p.x_m, p.y_m]).collect(),
        rgb: RED,
        width_px: 1.5,
        dashed: false,
        label: "robot".into(),
    });
    f
}

/// Fig. 15: left and right wheel speeds over the samples.
pub fn fig15_wheels(run: &RunOutput) -> Figure {
    let s = &run.summary;
    let mut f = Figure::new(
        &format!("{}: wheel speeds (Fig. 15)", s.scenario),
        "sample (10 per s)",
        "wheel speed (r/min)",
    );
    for (k, (rgb, label)) in [(RED, "left wheel"), (BLUE, "right wheel")]
        .into_iter()
        .enumerate()
    {
        f.items.push(Item::Line {
            points: run
                .trace
                .iter()
                .map(|p| [p.step as f64, p.wheel_rpm[k]])
                .collect(),
            rgb,
            width_px: 1.5,
            dashed: k == 1,
            label: label.into(),
        });
    }
    f
}

fn deviation_figure(
    run: &RunOutput,
    title: &str,
    y_label: &str,
    value: impl Fn(&crate::sim::TracePoint) -> f64,
    paper: Option<[f64; 2]>,
) -> Figure {
    let mut f = Figure::new(title, "sample (10 per s)", y_label);
    if let Some([lo, hi]) = paper {
        for y in [lo, hi] {
            f.items.push(Item::HLine {
                y,
                rgb: PAPER,
                label: "paper's range".into(),
            });
        }
    }
    f.items.push(Item::Line {
        points: run
            .trace
            .iter()
            .map(|p| [p.step as f64, value(p)])
            .collect(),
        rgb: RED,
        width_px: 1.5,
        dashed: false,
        label: "simulated".into(),
    });
    f
}

/// Fig. 16: lateral deviation ΔS (cm; negative = left) with the paper's range.
pub fn fig16_lateral(run: &RunOutput, paper: &PaperFigures) -> Figure {
    deviation_figure(
        run,
        &format!("{}: lateral deviation ΔS (Fig. 16)", run.summary.scenario),
        "ΔS (cm, − = left)",
        |p| p.lateral_dev_cm,
        paper.lateral_dev_cm,
    )
}

/// Fig. 17: heading deviation Δψ (degrees; negative = left) with the paper's range.
pub fn fig17_heading(run: &RunOutput, paper: &PaperFigures) -> Figure {
    deviation_figure(
        run,
        &format!("{}: heading deviation Δψ (Fig. 17)", run.summary.scenario),
        "Δψ (°, − = left)",
        |p| p.heading_dev_deg,
        paper.heading_dev_deg,
    )
}

/// `v` with two decimals, never "-0.00".
fn fmt2(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" { "0.00".into() } else { s }
}

fn range(r: Option<[f64; 2]>) -> String {
    r.map(|[a, b]| format!("{a}..{b}"))
        .unwrap_or_else(|| "-".into())
}

/// The results table: one line per run, our figures beside the paper's.
pub fn results_table(runs: &[(RunSummary, PaperFigures)]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{:<14} {:>5} {:>6} {:>5} {:>9} {:>7}  {:>13} {:>11}  {:>13} {:>11}  {:>6} {:>5}  verdict",
        "scenario",
        "m/s",
        "done",
        "hit",
        "clear m",
        "time s",
        "ΔS cm",
        "paper",
        "Δψ °",
        "paper",
        "spread",
        "paper"
    );
    for (s, p) in runs {
        let clear = s
            .min_clearance_m
            .map(|c| format!("{c:.3}"))
            .unwrap_or_else(|| "-".into());
        let spread = s
            .wheel_rpm_spread_straight
            .map(|v| format!("{v:.2}"))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            t,
            "{:<14} {:>5} {:>6} {:>5} {:>9} {:>7.1}  {:>13} {:>11}  {:>13} {:>11}  {:>6} {:>5}  {}",
            s.scenario,
            fmt2(s.speed_mps),
            if s.completed { "yes" } else { "NO" },
            if s.collided { "YES" } else { "no" },
            clear,
            s.time_s,
            format!(
                "{}..{}",
                fmt2(s.lateral_dev_cm.min),
                fmt2(s.lateral_dev_cm.max)
            ),
            range(p.lateral_dev_cm),
            format!(
                "{}..{}",
                fmt2(s.heading_dev_deg.min),
                fmt2(s.heading_dev_deg.max)
            ),
            range(p.heading_dev_deg),
            spread,
            p.wheel_rpm_spread_straight
                .map(|v| v.to_string())
                .unwrap_or_else(|| "-".into()),
            if s.passed {
                "pass".to_string()
            } else {
                format!("FAIL: {}", s.failures.join("; "))
            }
        );
    }
    t
}
