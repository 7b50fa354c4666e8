//! Heading control of §3.3.2, Eq. (13)-(18).
//!
//! Angles are rad, CCW, in whatever fixed frame the caller keeps θ and β in (the world frame, or
//! the odometry frame). Departure from the paper: Eq. (16)-(18) print `α sin(...)`, which is
//! `arcsin` (the angle whose sine is the lateral offset over the look-ahead, Fig. 7); Eq. (18)'s
//! "others" branch prints `θ_{v,k} + θ_{v,k} Δt`, which is Eq. (14) `θ_{v,k} + θ̇_{v,k} Δt`.
//!
//! Second departure, Eq. (15): as printed, `θ_{v,k+1} = β_rows + α` with Eq. (16)-(17) mirrors
//! the heading error every step (for τ = 0, `θ_{k+1} − β ≈ (1 − vΔt/l_AC)(β − θ_k)`): in closed
//! loop the robot weaves and only half of τ_rows is corrected (a lateral time constant of
//! 2 l_AC / v). Eq. (16)-(17) compute the bearing of the navigation point C from the robot's
//! heading — `γ + τ_rows` is C's lateral offset in the robot frame when C lies `l_AC − vΔt` along
//! the track from where the robot will be — so we add α to the robot's heading,
//! `θ_{v,k+1} = θ_{v,k} + α`. That is pure pursuit of C: the heading error decays by `vΔt/l_AC`
//! per step and the robot settles on `β_rows + asin(τ_rows/l_AC)`, converging onto the line with
//! a time constant `l_AC / v`. (It is the paper's Eq. (15) if β_rows there is read relative to
//! the robot's heading.)

use crate::math::{Real, wrap_angle_rad};

/// Eq. (13): the control input `u = [v_A, θ_A, τ_rows, α_rows]ᵀ`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingInput {
    /// v_A: forward speed (m/s), from the wheels.
    pub v_mps: Real,
    /// θ_A: measured yaw rate (rad/s).
    pub yaw_rate_rad_s: Real,
    /// τ_rows: lateral offset of the tracked guide line at the previous frame (m).
    pub tau_rows_m: Real,
    /// α_rows: tracking flag; true while the guide line is tracked (Eq. 18, first branch).
    pub tracking: bool,
}

/// Eq. (14): dead reckoning, `θ_{k+1} = θ_k + θ̇_k Δt`.
pub fn eq14_dead_reckoning(theta_k_rad: Real, yaw_rate_rad_s: Real, dt_s: Real) -> Real {
    wrap_angle_rad(theta_k_rad + yaw_rate_rad_s * dt_s)
}

/// Eq. (17): `γ = (l_AC − v_{A,k} Δt) sin(β_rows − θ_{v,k})`.
pub fn eq17_gamma(
    lookahead_m: Real,
    v_mps: Real,
    dt_s: Real,
    beta_rows_rad: Real,
    theta_k_rad: Real,
) -> Real {
    (lookahead_m - v_mps * dt_s) * (beta_rows_rad - theta_k_rad).sin()
}

/// Eq. (16): `α = arcsin((γ + τ_rows)/l_AC)`. The argument is clamped to [−1, 1] (departure: the
/// paper does not say what happens when the offset exceeds the look-ahead; saturating at ±90°
/// turns the robot straight at the line).
pub fn eq16_alpha(gamma_m: Real, tau_rows_m: Real, lookahead_m: Real) -> Real {
    ((gamma_m + tau_rows_m) / lookahead_m)
        .clamp(-1.0, 1.0)
        .asin()
}

/// Eq. (15), with the module's departure: `θ_{v,k+1} = θ_{v,k} + α`, the robot turned towards the
/// navigation point C (the paper prints `β_rows + α`, which makes the loop weave).
pub fn eq15_heading(theta_k_rad: Real, alpha_rad: Real) -> Real {
    wrap_angle_rad(theta_k_rad + alpha_rad)
}

/// Eq. (18): the next heading. Tracking: Eq. (15)-(17) towards the navigation point C on the
/// guide line of direction `beta_rows_rad` (see the module doc for how Eq. (15) is read);
/// otherwise Eq. (14).
pub fn eq18_next_heading(
    theta_k_rad: Real,
    beta_rows_rad: Real,
    u: &HeadingInput,
    lookahead_m: Real,
    dt_s: Real,
) -> Real {
    if u.tracking {
        let gamma = eq17_gamma(lookahead_m, u.v_mps, dt_s, beta_rows_rad, theta_k_rad);
        eq15_heading(theta_k_rad, eq16_alpha(gamma, u.tau_rows_m, lookahead_m))
    } else {
        eq14_dead_reckoning(theta_k_rad, u.yaw_rate_rad_s, dt_s)
    }
}

/// Eq. (18), tracking branch, as the controller steers: the yaw rate that takes the robot along
/// the circular arc through the navigation point C, `ω = 2 v sin α / l`, where α is C's bearing
/// from the robot's heading (Eq. 16: `sin α` is C's lateral offset over the distance l to it).
///
/// Departure from the paper: Eq. (15)/(18) give the heading θ_{v,k+1} to hold at the next frame,
/// and turning to it within one period makes the robot chase C with its nose: on a bend of
/// radius R it then settles on the inside, at radius √(R² − l²) (12 cm inside a 1.07 m bend at
/// l = 0.5 m). The arc through C is exact on straights and circular bends, and on a straight
/// gives the critically damped lateral loop (ζ = 0.71, ω_n = √2 v / l). With v = 0 the robot
/// does not turn (it stands on the track waiting for the fuzzy speed). Distances under 1 mm are
/// treated as 1 mm.
pub fn eq18_pursuit_yaw_rate(v_mps: Real, alpha_rad: Real, distance_m: Real) -> Real {
    2.0 * v_mps * alpha_rad.sin() / distance_m.max(1e-3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq14_by_hand() {
        assert!((eq14_dead_reckoning(0.5, 0.2, 0.1) - 0.52).abs() < 1e-15);
        // Wraps past π.
        assert!((eq14_dead_reckoning(3.1, 1.0, 0.1) - (3.2 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    #[test]
    fn eq15_to_17_by_hand() {
        // l_AC = 0.5, v = 0.2, Δt = 0.1, β − θ = 30°: γ = 0.48·0.5 = 0.24.
        let g = eq17_gamma(0.5, 0.2, 0.1, 30f64.to_radians(), 0.0);
        assert!((g - 0.24).abs() < 1e-12);
        // τ = 0.01: α = asin(0.25/0.5) = 30°.
        let a = eq16_alpha(g, 0.01, 0.5);
        assert!((a - 30f64.to_radians()).abs() < 1e-12);
        assert!((eq15_heading(30f64.to_radians(), a) - 60f64.to_radians()).abs() < 1e-12);
        // Saturation.
        assert_eq!(eq16_alpha(1.0, 0.0, 0.5), std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn eq18_branches() {
        let tracking = HeadingInput {
            v_mps: 0.2,
            yaw_rate_rad_s: 0.7,
            tau_rows_m: 0.01,
            tracking: true,
        };
        // θ = 0, β = 30°: α = 30° (as in eq15_to_17_by_hand), added to the robot's heading.
        let h = eq18_next_heading(0.0, 30f64.to_radians(), &tracking, 0.5, 0.1);
        assert!((h - 30f64.to_radians()).abs() < 1e-12);
        // On the line and aligned: heading stays on the line.
        let aligned = HeadingInput {
            tau_rows_m: 0.0,
            ..tracking
        };
        assert!((eq18_next_heading(0.3, 0.3, &aligned, 0.5, 0.1) - 0.3).abs() < 1e-15);
        let lost = HeadingInput {
            tracking: false,
            ..tracking
        };
        assert!((eq18_next_heading(0.0, 1.0, &lost, 0.5, 0.1) - 0.07).abs() < 1e-15);
    }

    /// Closed loop on a unicycle that reaches the commanded heading each step: starting 0.2 m
    /// right of the line y = 0 and 20° off, the robot converges onto the line without weaving
    /// (the printed Eq. (15), `β + α`, flips the heading error's sign every step).
    #[test]
    fn eq18_closed_loop_converges_onto_the_line_without_weaving() {
        let (v, dt, l) = (0.2, 0.1, 0.5);
        let (mut y, mut theta) = (-0.2f64, -20f64.to_radians());
        let mut sign_flips = 0;
        let mut last_err = theta;
        for _ in 0..300 {
            let u = HeadingInput {
                v_mps: v,
                yaw_rate_rad_s: 0.0,
                tau_rows_m: -y, // the line lies on the robot's left when y < 0
                tracking: true,
            };
            theta = eq18_next_heading(theta, 0.0, &u, l, dt);
            y += v * dt * theta.sin();
            if theta * last_err < 0.0 && theta.abs() > 1e-3 {
                sign_flips += 1;
            }
            last_err = theta;
        }
        assert!(y.abs() < 1e-3, "lateral offset {y}");
        assert!(theta.abs() < 1e-3, "heading {theta}");
        assert!(
            sign_flips <= 1,
            "heading error changed sign {sign_flips} times"
        );
    }
}
