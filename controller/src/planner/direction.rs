//! Passable intervals, VFH+ direction choice under the dynamic constraint, and the speed law.

use super::PlannerConfig;
use super::histogram::{InflatedObstacle, PolarHistogram};
use crate::math::{Real, wrap_angle_rad};
use std::f64::consts::PI;

/// A run of passable sectors, robot frame: from `start_rad` counter-clockwise to `end_rad`
/// (`start_rad` in (−π, π], `end_rad` = `start_rad` + the width, so it may exceed π). A full
/// circle is `(−π, π)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassableInterval {
    /// Clockwise edge (rad).
    pub start_rad: Real,
    /// Counter-clockwise edge (rad).
    pub end_rad: Real,
}

impl PassableInterval {
    /// True if `angle_rad` lies in the interval (edges included).
    pub fn contains(&self, angle_rad: Real) -> bool {
        let off = (angle_rad - self.start_rad).rem_euclid(std::f64::consts::TAU);
        off <= self.end_rad - self.start_rad + 1e-12
    }
}

/// The planner's decision for one scan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plan {
    /// Passable intervals (clear to the look-ahead if any sector is, else free of Eq. 12 blocks).
    pub intervals: Vec<PassableInterval>,
    /// True when `intervals` are only free at the stop distance (nothing is clear to the
    /// look-ahead).
    pub creeping: bool,
    /// Chosen direction (rad, robot frame), `None` when nothing is passable.
    pub direction_rad: Option<Real>,
    /// True when the chosen direction is outside the dynamic-constraint angle: turn on the spot.
    pub turn_in_place: bool,
    /// Commanded forward speed (m/s).
    pub speed_mps: Real,
    /// Clearance (m) along the robot's x axis to the nearest inflated obstacle.
    pub nearest_ahead_m: Option<Real>,
}

/// VFH+ direction selection with its state (the previous direction).
#[derive(Debug, Clone, Default)]
pub struct Planner {
    previous_rad: Option<Real>,
    plan: Plan,
}

/// The VFH+ cost of a candidate direction `c`: `μ1·Δ(c, target) + μ2·Δ(c, current) +
/// μ3·Δ(c, previous)`, Δ the absolute wrapped angle (Ulrich & Borenstein 1998; the paper's
/// "improved VFH+" keeps it). The current heading in the robot frame is 0. With no previous
/// direction, the μ3 term compares with the current heading.
pub fn vfh_cost(cfg: &PlannerConfig, c: Real, target: Real, previous: Option<Real>) -> Real {
    let d = |a: Real, b: Real| wrap_angle_rad(a - b).abs();
    cfg.mu_target * d(c, target)
        + cfg.mu_current * d(c, 0.0)
        + cfg.mu_previous * d(c, previous.unwrap_or(0.0))
}

/// Speed law (the paper gives none): `v = cruise · clamp((d − T)/(slow − T), 0, 1)` with `d` the
/// clearance along the chosen direction to the nearest inflated obstacle that ray meets (0 inside
/// one). It falls linearly from the cruise speed at `slow_distance_m` to 0 at the stop distance T.
/// Obstacles beside the ray do not slow the robot: inflation by half the robot width plus the
/// safety margin already keeps it clear of them, and counting them made the robot creep to a halt
/// beside a tube it had already passed (co-simulation `six-obstacles`).
pub fn speed_law(
    cfg: &PlannerConfig,
    cruise_mps: Real,
    direction: Real,
    obstacles: &[InflatedObstacle],
) -> Real {
    let d = obstacles
        .iter()
        .filter_map(|o| o.ray_clearance(direction))
        .fold(Real::INFINITY, Real::min);
    let s = ((d - cfg.threshold_m) / (cfg.slow_distance_m - cfg.threshold_m)).clamp(0.0, 1.0);
    cruise_mps * s
}

impl Planner {
    /// The last plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Forgets the previous direction.
    pub fn reset(&mut self) {
        self.previous_rad = None;
    }

    /// The remembered previous direction (rad, robot frame of the last plan): the planner's only
    /// state between scans, exposed so the step controller can save and restore it.
    pub fn previous_direction_rad(&self) -> Option<Real> {
        self.previous_rad
    }

    /// Restores a direction saved with [`Planner::previous_direction_rad`].
    pub fn set_previous_direction_rad(&mut self, previous_rad: Option<Real>) {
        self.previous_rad = previous_rad;
    }

    /// Plans on `hist` (built from `obstacles`): passable intervals, the direction nearest in VFH+
    /// cost to `target_rad` among those within ±`dynamic_constraint_deg` (or, if none is, the best
    /// of all with a turn on the spot), and the speed. `rotation_since_last_rad` (robot yaw change
    /// since the previous plan) keeps the remembered direction in the current robot frame.
    pub fn plan_step(
        &mut self,
        cfg: &PlannerConfig,
        hist: &PolarHistogram,
        obstacles: &[InflatedObstacle],
        target_rad: Real,
        rotation_since_last_rad: Real,
        cruise_mps: Real,
    ) -> &Plan {
        let previous = self
            .previous_rad
            .map(|p| wrap_angle_rad(p - rotation_since_last_rad));
        let plan = &mut self.plan;
        plan.intervals.clear();
        plan.creeping = !hist.sectors.iter().any(|s| s.clear);
        let free = |i: usize| {
            let s = &hist.sectors[i];
            if plan.creeping { !s.blocked } else { s.clear }
        };
        collect_intervals(hist, free, &mut plan.intervals);

        let dyn_lim = cfg.dynamic_constraint_deg.to_radians();
        let mut best_in: Option<(Real, Real)> = None;
        let mut best_any: Option<(Real, Real)> = None;
        let better = |c: Real, cost: Real, cur: Option<(Real, Real)>| match cur {
            None => true,
            Some((bc, bcost)) => (cost, c.abs(), c) < (bcost, bc.abs(), bc),
        };
        for iv in &plan.intervals {
            let half = 0.5 * hist.width_rad;
            let full = iv.end_rad - iv.start_rad >= 2.0 * PI - 1e-9;
            let mut cands = [
                target_rad,
                0.0,
                previous.unwrap_or(0.0),
                dyn_lim,
                -dyn_lim,
                0.0,
                0.0,
            ];
            // Edge sectors' centres (not the edges themselves: a sector is the planning unit).
            cands[5] = iv.start_rad + if full { 0.0 } else { half };
            cands[6] = iv.end_rad - if full { 0.0 } else { half };
            for c in cands {
                let c = wrap_angle_rad(c);
                if !iv.contains(c) {
                    continue;
                }
                let cost = vfh_cost(cfg, c, target_rad, previous);
                if better(c, cost, best_any) {
                    best_any = Some((c, cost));
                }
                if c.abs() <= dyn_lim + 1e-12 && better(c, cost, best_in) {
                    best_in = Some((c, cost));
                }
            }
        }
        let (choice, turn) = match (best_in, best_any) {
            (Some((c, _)), _) => (Some(c), false),
            (None, Some((c, _))) => (Some(c), true),
            (None, None) => (None, false),
        };
        plan.direction_rad = choice;
        plan.turn_in_place = turn;
        plan.speed_mps = match choice {
            Some(c) if !turn => speed_law(cfg, cruise_mps, c, obstacles),
            _ => 0.0,
        };
        plan.nearest_ahead_m = obstacles
            .iter()
            .filter_map(|o| o.ray_clearance(0.0))
            .fold(None, |a: Option<Real>, l| Some(a.map_or(l, |b| b.min(l))));
        self.previous_rad = choice.or(self.previous_rad);
        &self.plan
    }
}

/// Runs of sectors for which `free(i)` holds, wrapping around the circle.
fn collect_intervals(
    hist: &PolarHistogram,
    free: impl Fn(usize) -> bool,
    out: &mut Vec<PassableInterval>,
) {
    let n = hist.sectors.len();
    let w = hist.width_rad;
    if n == 0 {
        return;
    }
    if (0..n).all(&free) {
        out.push(PassableInterval {
            start_rad: -PI,
            end_rad: PI,
        });
        return;
    }
    // Start scanning just after a blocked sector so no run is split by the wrap.
    let first_blocked = (0..n).find(|&i| !free(i)).unwrap_or(0);
    let mut k = 0;
    while k < n {
        let i = (first_blocked + 1 + k) % n;
        if !free(i) {
            k += 1;
            continue;
        }
        let mut len = 0;
        while len < n && free((i + len) % n) {
            len += 1;
        }
        let start = wrap_angle_rad(hist.sectors[i].center_rad - 0.5 * w);
        out.push(PassableInterval {
            start_rad: start,
            end_rad: start + len as Real * w,
        });
        k += len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Point2;

    fn obstacle(x: f64, y: f64, r: f64) -> InflatedObstacle {
        InflatedObstacle {
            center: Point2::new(x, y),
            radius_m: r,
        }
    }

    fn run(obs: &[InflatedObstacle], target: f64) -> Plan {
        let cfg = PlannerConfig::default();
        let mut h = PolarHistogram::default();
        h.build(&cfg, obs);
        let mut p = Planner::default();
        p.plan_step(&cfg, &h, obs, target, 0.0, 0.2).clone()
    }

    #[test]
    fn free_space_goes_to_the_target_at_cruise_speed() {
        let p = run(&[], 0.2);
        assert_eq!(
            p.intervals,
            vec![PassableInterval {
                start_rad: -PI,
                end_rad: PI
            }]
        );
        assert_eq!(p.direction_rad, Some(0.2));
        assert_eq!(p.speed_mps, 0.2);
        assert_eq!(p.nearest_ahead_m, None);
        // Cost by hand: 5·|0.2−0.2| + 2·0.2 + 2·0.2 = 0.8 beats 0 (5·0.2 = 1.0).
        assert!((vfh_cost(&PlannerConfig::default(), 0.2, 0.2, None) - 0.8).abs() < 1e-12);
    }

    #[test]
    fn obstacle_ahead_is_passed_at_the_nearer_edge() {
        // Inflated radius 0.425 at 1 m, slightly left: ±25° around 3° are not clear.
        let o = obstacle(1.0, 0.05, 0.425);
        let p = run(&[o], 0.0);
        let d = p.direction_rad.unwrap();
        // Bearing 2.86°, inflated half-angle asin(0.425/1.00125) = 25.12°. Left: sector 6 (30°,
        // nearest edge 24.64° off the bearing) is still hit, so the left interval starts at
        // 32.5°. Right: sector 67 (−25°, nearest edge 25.36° off) is free, and its centre is the
        // cheapest candidate inside the ±30° constraint.
        assert!((d + 25f64.to_radians()).abs() < 1e-9, "{d}");
        assert!(!p.turn_in_place);
        assert!(
            (p.nearest_ahead_m.unwrap() - (1.0 - (0.425f64.powi(2) - 0.0025).sqrt())).abs() < 1e-12
        );
        // Speed: the chosen ray (−25°) is 27.86° off the bearing, outside the inflated
        // half-angle 25.12°, so it meets no obstacle and the robot keeps its cruise speed.
        assert_eq!(p.speed_mps, 0.2);
        // Along the ray straight at the obstacle the law would slow it: clearance
        // 1.00125 − 0.425 = 0.576 -> (0.576 − 0.2)/0.8 · 0.2.
        let clearance = (1.0f64 + 0.0025).sqrt() - 0.425;
        let v = speed_law(&PlannerConfig::default(), 0.2, o.bearing(), &[o]);
        assert!((v - 0.2 * (clearance - 0.2) / 0.8).abs() < 1e-12, "{v}");
    }

    #[test]
    fn wide_block_means_turn_in_place() {
        // A wall of obstacles across the front within the look-ahead: ±60° blocked.
        let obs: Vec<_> = (-6..=6)
            .map(|k| {
                let a = (k as f64 * 10.0).to_radians();
                obstacle(0.9 * a.cos(), 0.9 * a.sin(), 0.2)
            })
            .collect();
        let p = run(&obs, 0.0);
        let d = p.direction_rad.unwrap();
        assert!(d.abs() > 30f64.to_radians());
        assert!(p.turn_in_place);
        assert_eq!(p.speed_mps, 0.0);
    }

    #[test]
    fn surrounded_robot_has_no_direction() {
        let obs: Vec<_> = (0..36)
            .map(|k| {
                let a = (k as f64 * 10.0).to_radians();
                obstacle(0.5 * a.cos(), 0.5 * a.sin(), 0.4)
            })
            .collect();
        let p = run(&obs, 0.0);
        assert!(p.creeping);
        assert!(p.intervals.is_empty());
        assert_eq!(p.direction_rad, None);
        assert_eq!(p.speed_mps, 0.0);
    }

    #[test]
    fn intervals_wrap_around_behind() {
        // Obstacle straight ahead only: one interval from ~+27.5° round the back to ~−27.5°.
        let p = run(&[obstacle(1.0, 0.0, 0.425)], 0.0);
        assert_eq!(p.intervals.len(), 1);
        let iv = p.intervals[0];
        assert!((iv.start_rad - 27.5f64.to_radians()).abs() < 1e-9);
        assert!((iv.end_rad - (2.0 * PI - 27.5f64.to_radians())).abs() < 1e-9);
        assert!(iv.contains(PI) && !iv.contains(0.0));
    }

    #[test]
    fn previous_direction_breaks_the_symmetry() {
        let cfg = PlannerConfig::default();
        let o = [obstacle(1.0, 0.0, 0.425)];
        let mut h = PolarHistogram::default();
        h.build(&cfg, &o);
        let mut p = Planner::default();
        let first = p
            .plan_step(&cfg, &h, &o, 0.0, 0.0, 0.2)
            .direction_rad
            .unwrap();
        // Same scene again: the remembered direction keeps the same side.
        let second = p
            .plan_step(&cfg, &h, &o, 0.0, 0.0, 0.2)
            .direction_rad
            .unwrap();
        assert_eq!(first, second);
        // The ±30° tie goes to −30° by default; remembered −30° after the robot turned −60° is +30°
        // in the new frame, and that side wins.
        assert!((first + 30f64.to_radians()).abs() < 1e-9);
        let mut q = Planner {
            previous_rad: Some(-30f64.to_radians()),
            ..Default::default()
        };
        let third = q
            .plan_step(&cfg, &h, &o, 0.0, -60f64.to_radians(), 0.2)
            .direction_rad
            .unwrap();
        assert!((third - 30f64.to_radians()).abs() < 1e-9);
    }
}
