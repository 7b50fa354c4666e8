//! The fuzzy track controller (§4.3): triangular memberships (Eq. 27–28), the nine rules of
//! Table 3, weighted-average defuzzification (Eq. 29–30).
//!
//! θ convention (the paper's): degrees, 90 = straight ahead, > 90 = turn left (more track on the
//! left, rule 7: Large/Small -> 135°), < 90 = turn right.

use super::Breakpoints;

/// Membership degrees (Small, Medium, Large) of one input.
pub type Degrees3 = [f64; 3];

/// Eq. (27)/(28): the S, M, L triangular memberships of `x` (px) with breakpoints `b`.
pub fn memberships(x: f64, b: &Breakpoints) -> Degrees3 {
    let small = if (0.0..=b.s_b).contains(&x) {
        1.0
    } else if b.s_b < x && x < b.s_c {
        (b.s_c - x) / (b.s_c - b.s_b)
    } else {
        0.0
    };
    let medium = if b.m_a < x && x < b.m_b {
        (x - b.m_a) / (b.m_b - b.m_a)
    } else if b.m_b <= x && x <= b.m_c {
        (b.m_c - x) / (b.m_c - b.m_b)
    } else {
        0.0
    };
    let large = if b.l_a < x && x < b.l_b {
        (x - b.l_a) / (b.l_b - b.l_a)
    } else if x >= b.l_b {
        1.0
    } else {
        0.0
    };
    [small, medium, large]
}

/// Table 3 as a 3×3 grid, `[PCLeft S/M/L][PCRight S/M/L]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuleTable {
    /// Rule speeds v_vis,i (before the gain K of Eq. 29).
    pub v: [[f64; 3]; 3],
    /// Rule angles θ_vis,i (deg).
    pub theta_deg: [[f64; 3]; 3],
}

impl RuleTable {
    /// Table 3 exactly as printed (rules 1–9 read row by row).
    pub fn paper() -> RuleTable {
        RuleTable {
            v: [[0.9, 0.5, 0.1], [0.5, 0.9, 0.5], [0.1, 0.5, 0.9]],
            theta_deg: [
                [90.0, 67.0, 45.0],
                [112.0, 90.0, 67.0],
                [135.0, 112.0, 60.0],
            ],
        }
    }

    /// Our default: Table 3 made mirror-symmetric, so that a frame and its mirror image steer by
    /// exactly opposite amounts. Rule 9 (Large, Large) -> 90° instead of the printed 60°: both
    /// sides wider than expected means the robot is centred on a wide stretch (a junction, §4.1,
    /// or the track closer than expected); nothing in the image says "turn right", and rule 1
    /// (Small, Small) -> 90° is its mirror partner in the paper itself. The printed 67°/112° pairs
    /// (which sum to 179°) become 67.5°/112.5°. Speeds are the paper's.
    pub fn symmetric() -> RuleTable {
        RuleTable {
            v: [[0.9, 0.5, 0.1], [0.5, 0.9, 0.5], [0.1, 0.5, 0.9]],
            theta_deg: [
                [90.0, 67.5, 45.0],
                [112.5, 90.0, 67.5],
                [135.0, 112.5, 90.0],
            ],
        }
    }
}

/// Output of [`defuzzify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyCommand {
    /// v_vis (Eq. 29), m/s after the gain.
    pub v_vis: f64,
    /// θ_vis (Eq. 30), degrees.
    pub theta_vis_deg: f64,
    /// Sum of rule firing strengths; 0 means no rule fired (then v = 0, θ = 90°).
    pub total_strength: f64,
}

/// Eq. (29)–(30): firing strength α_i = min(μ_left, μ_right) (Mamdani AND; the paper does not say
/// which t-norm), then v_vis = K·Σ v_i α_i / Σ α_i and θ_vis = Σ θ_i α_i / Σ α_i.
pub fn defuzzify(left: Degrees3, right: Degrees3, rules: &RuleTable, gain: f64) -> FuzzyCommand {
    let (mut sw, mut sv, mut st) = (0.0, 0.0, 0.0);
    for (i, &ml) in left.iter().enumerate() {
        for (j, &mr) in right.iter().enumerate() {
            let a = ml.min(mr);
            sw += a;
            sv += a * rules.v[i][j];
            st += a * rules.theta_deg[i][j];
        }
    }
    if sw > 0.0 {
        FuzzyCommand {
            v_vis: gain * sv / sw,
            theta_vis_deg: st / sw,
            total_strength: sw,
        }
    } else {
        FuzzyCommand {
            v_vis: 0.0,
            theta_vis_deg: 90.0,
            total_strength: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn membership_hand_values() {
        let b = Breakpoints {
            s_b: 10.0,
            s_c: 30.0,
            m_a: 20.0,
            m_b: 40.0,
            m_c: 60.0,
            l_a: 50.0,
            l_b: 70.0,
        };
        assert_eq!(memberships(5.0, &b), [1.0, 0.0, 0.0]);
        assert_eq!(memberships(25.0, &b), [0.25, 0.25, 0.0]);
        assert_eq!(memberships(40.0, &b), [0.0, 1.0, 0.0]);
        assert_eq!(memberships(55.0, &b), [0.0, 0.25, 0.25]);
        assert_eq!(memberships(100.0, &b), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn defuzzify_hand_values() {
        let t = RuleTable::symmetric();
        // Centred: both Medium -> rule 5.
        let c = defuzzify([0.0, 1.0, 0.0], [0.0, 1.0, 0.0], &t, 0.5);
        assert_eq!((c.v_vis, c.theta_vis_deg), (0.45, 90.0));
        // Left half M half L, right half S half M: rules 4, 5, 7, 8 at 0.5 each:
        // θ = (112.5 + 90 + 135 + 112.5)/4 = 112.5; v = (0.5 + 0.9 + 0.1 + 0.5)/4 = 0.5.
        let c = defuzzify([0.0, 0.5, 0.5], [0.5, 0.5, 0.0], &t, 1.0);
        assert!((c.theta_vis_deg - 112.5).abs() < 1e-12 && (c.v_vis - 0.5).abs() < 1e-12);
        // Paper rule 9.
        let p = defuzzify([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], &RuleTable::paper(), 1.0);
        assert_eq!(p.theta_vis_deg, 60.0);
        let s = defuzzify([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], &t, 1.0);
        assert_eq!(s.theta_vis_deg, 90.0);
        assert_eq!(defuzzify([0.0; 3], [0.0; 3], &t, 1.0).total_strength, 0.0);
    }

    #[test]
    fn symmetric_table_mirrors() {
        let t = RuleTable::symmetric();
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(t.theta_deg[i][j], 180.0 - t.theta_deg[j][i]);
                assert_eq!(t.v[i][j], t.v[j][i]);
            }
        }
    }
}
