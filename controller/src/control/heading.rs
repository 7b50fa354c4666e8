//! Heading control of §3.3.2, Eq. (13)-(18).
//!
//! Angles are rad, CCW, in whatever fixed frame the caller keeps θ and β in (the world frame, or
//! the odometry frame). Departure from the paper: Eq. (16)-(18) print `α sin(...)`, which is
//! `arcsin` (the angle whose sine is the lateral offset over the look-ahead, Fig. 7); Eq. (18)'s
//! "others" branch prints `θ_{v,k} + θ_{v,k} Δt`, which is Eq. (14) `θ_{v,k} + θ̇_{v,k} Δt`.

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

/// Eq. (15): `θ_{v,k+1} = β_rows + α`.
pub fn eq15_heading(beta_rows_rad: Real, alpha_rad: Real) -> Real {
    wrap_angle_rad(beta_rows_rad + alpha_rad)
}

/// Eq. (18): the next heading. Tracking: Eq. (15)-(17) towards the guide line of direction
/// `beta_rows_rad`; otherwise Eq. (14).
pub fn eq18_next_heading(
    theta_k_rad: Real,
    beta_rows_rad: Real,
    u: &HeadingInput,
    lookahead_m: Real,
    dt_s: Real,
) -> Real {
    if u.tracking {
        let gamma = eq17_gamma(lookahead_m, u.v_mps, dt_s, beta_rows_rad, theta_k_rad);
        eq15_heading(beta_rows_rad, eq16_alpha(gamma, u.tau_rows_m, lookahead_m))
    } else {
        eq14_dead_reckoning(theta_k_rad, u.yaw_rate_rad_s, dt_s)
    }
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
        let h = eq18_next_heading(0.0, 30f64.to_radians(), &tracking, 0.5, 0.1);
        assert!((h - 60f64.to_radians()).abs() < 1e-12);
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
}
