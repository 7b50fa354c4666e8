//! The 2-D world the robot drives in: a guide track, ground, cylindrical obstacles (the paper's
//! 20 cm plastic tubes, tree trunks of an orchard row) and convex polygons, and ground shadows.
//!
//! Obstacles are parry2d shapes, so that the LiDAR model's ray casts and the footprint collision
//! checks ask the same geometry. Coordinates are kept in `f64`; parry2d (f32) only sees positions
//! relative to the obstacle, so precision does not degrade far from the origin.

use super::track::Track;
use parry2d::math::{Pose, Vector};
use parry2d::query::{self, Ray};
use parry2d::shape::{Ball, ConvexPolygon, Cuboid, Shape};

/// What an obstacle stands for (plots and reports only; the geometry is what counts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObstacleKind {
    /// A placed obstacle (the paper's tubes).
    Obstacle,
    /// A tree trunk of an orchard row.
    Trunk,
    /// A convex block (a wall, a crate).
    Block,
}

#[derive(Debug, Clone)]
enum Geometry {
    Ball(Ball),
    Polygon(ConvexPolygon),
}

/// One obstacle: a vertical cylinder or a convex prism, seen by the LiDAR and hit by the robot.
#[derive(Debug, Clone)]
pub struct Obstacle {
    /// What it represents.
    pub kind: ObstacleKind,
    /// Centre (circle centre or polygon vertex mean), world frame (m).
    pub center: [f64; 2],
    /// Radius of the circle around `center` that contains the whole obstacle (m).
    pub bounding_radius_m: f64,
    /// Polygon vertices relative to `center` (empty for a cylinder).
    local_vertices: Vec<[f64; 2]>,
    geometry: Geometry,
}

/// Why an obstacle cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObstacleError {
    /// Diameter not finite and > 0, or a centre not finite.
    #[error("cylinder at {center:?} with diameter {diameter_m}: must be finite, diameter > 0")]
    BadCylinder {
        /// Centre given.
        center: [f64; 2],
        /// Diameter given.
        diameter_m: f64,
    },
    /// The polygon is degenerate (fewer than 3 non-collinear points) or has non-finite points.
    #[error("polygon {0:?} is not a proper convex polygon (3+ finite, non-collinear points)")]
    BadPolygon(Vec<[f64; 2]>),
}

fn v2(x: f64, y: f64) -> Vector {
    Vector::new(x as f32, y as f32)
}

impl Obstacle {
    /// A vertical cylinder of `diameter_m` at `center`.
    pub fn cylinder(
        kind: ObstacleKind,
        center: [f64; 2],
        diameter_m: f64,
    ) -> Result<Self, ObstacleError> {
        if !(center[0].is_finite()
            && center[1].is_finite()
            && diameter_m.is_finite()
            && diameter_m > 0.0)
        {
            return Err(ObstacleError::BadCylinder { center, diameter_m });
        }
        Ok(Obstacle {
            kind,
            center,
            bounding_radius_m: 0.5 * diameter_m,
            local_vertices: Vec::new(),
            geometry: Geometry::Ball(Ball::new((0.5 * diameter_m) as f32)),
        })
    }

    /// The convex hull of `points` as a prism.
    pub fn polygon(kind: ObstacleKind, points: &[[f64; 2]]) -> Result<Self, ObstacleError> {
        if points.len() < 3
            || points
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(ObstacleError::BadPolygon(points.to_vec()));
        }
        let n = points.len() as f64;
        let cx = points.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = points.iter().map(|p| p[1]).sum::<f64>() / n;
        let local: Vec<Vector> = points.iter().map(|p| v2(p[0] - cx, p[1] - cy)).collect();
        let poly = ConvexPolygon::from_convex_hull(&local)
            .filter(|p| p.points().len() >= 3)
            .ok_or_else(|| ObstacleError::BadPolygon(points.to_vec()))?;
        let local_vertices: Vec<[f64; 2]> = poly
            .points()
            .iter()
            .map(|v| [v.x as f64, v.y as f64])
            .collect();
        let r = local_vertices
            .iter()
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0, f64::max);
        Ok(Obstacle {
            kind,
            center: [cx, cy],
            bounding_radius_m: r,
            local_vertices,
            geometry: Geometry::Polygon(poly),
        })
    }

    /// Diameter for a cylinder, `None` for a polygon.
    pub fn diameter_m(&self) -> Option<f64> {
        match self.geometry {
            Geometry::Ball(_) => Some(2.0 * self.bounding_radius_m),
            Geometry::Polygon(_) => None,
        }
    }

    /// Polygon vertices in the world frame (empty for a cylinder).
    pub fn world_vertices(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.local_vertices
            .iter()
            .map(|v| [v[0] + self.center[0], v[1] + self.center[1]])
    }

    fn shape(&self) -> &dyn Shape {
        match &self.geometry {
            Geometry::Ball(b) => b,
            Geometry::Polygon(p) => p,
        }
    }

    /// Distance along the ray from `origin` in unit direction `dir` to the obstacle's surface,
    /// if it is hit within `max_m` (parry2d ray cast; a ray starting inside reports 0).
    pub fn cast_ray(&self, origin: [f64; 2], dir: [f64; 2], max_m: f64) -> Option<f64> {
        let ray = Ray::new(
            v2(origin[0] - self.center[0], origin[1] - self.center[1]),
            v2(dir[0], dir[1]),
        );
        self.shape()
            .cast_local_ray(&ray, max_m as f32, true)
            .map(|t| t as f64)
    }

    /// Separation between this obstacle and an oriented rectangle (centre, heading, half extents
    /// along and across the heading); 0 when they touch or overlap (parry2d distance query).
    pub fn distance_to_rectangle(&self, center: [f64; 2], heading_rad: f64, half: [f64; 2]) -> f64 {
        let rect = Cuboid::new(v2(half[0], half[1]));
        let rect_pose = Pose::new(
            v2(center[0] - self.center[0], center[1] - self.center[1]),
            heading_rad as f32,
        );
        query::distance(&rect_pose, &rect, &Pose::IDENTITY, self.shape())
            .map(|d| d.distance as f64)
            // Every pair used here (ball/polygon vs cuboid) is supported; treat the impossible
            // case as a touch, the conservative answer.
            .unwrap_or(0.0)
    }
}

/// A darker patch of ground (a canopy shadow): a disc with a brightness factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shadow {
    /// Centre (m, world).
    pub center: [f64; 2],
    /// Radius (m).
    pub radius_m: f64,
    /// Brightness multiplier inside the disc (0 = black, 1 = no shadow).
    pub brightness: f64,
}

/// Ground appearance for the camera renderer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Mean soil colour (sRGB).
    pub rgb: [u8; 3],
    /// Relative brightness variation of the texture (0 = flat).
    pub texture_contrast: f64,
    /// Texture cell size (m).
    pub texture_cell_m: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Ground {
            rgb: [120, 100, 75],
            texture_contrast: 0.15,
            texture_cell_m: 0.03,
        }
    }
}

/// The whole world.
#[derive(Debug, Clone)]
pub struct World {
    /// The guide track (its centre line is the reference for ΔS and Δψ).
    pub track: Track,
    /// Everything the LiDAR sees and the robot can hit.
    pub obstacles: Vec<Obstacle>,
    /// Ground shadows (camera only).
    pub shadows: Vec<Shadow>,
    /// Ground appearance (camera only).
    pub ground: Ground,
}

/// Result of a footprint check against every obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Smallest separation between the footprint and any obstacle (m); 0 when touching;
    /// `f64::INFINITY` with no obstacles.
    pub min_m: f64,
    /// Index of the nearest obstacle.
    pub nearest: Option<usize>,
}

impl Clearance {
    /// True when the footprint touches or overlaps an obstacle.
    pub fn collided(&self) -> bool {
        self.min_m <= 0.0
    }
}

impl World {
    /// Footprint clearance: the robot rectangle (`length_m` × `width_m`, centred at `center`,
    /// long side along `heading_rad`) against every obstacle. Obstacles whose bounding circle is
    /// farther than the current best are skipped (exact, just cheaper).
    pub fn clearance(
        &self,
        center: [f64; 2],
        heading_rad: f64,
        length_m: f64,
        width_m: f64,
    ) -> Clearance {
        let half = [0.5 * length_m, 0.5 * width_m];
        let rect_r = half[0].hypot(half[1]);
        let mut best = Clearance {
            min_m: f64::INFINITY,
            nearest: None,
        };
        for (i, o) in self.obstacles.iter().enumerate() {
            let d_centres = (o.center[0] - center[0]).hypot(o.center[1] - center[1]);
            if d_centres - rect_r - o.bounding_radius_m >= best.min_m {
                continue;
            }
            let d = o.distance_to_rectangle(center, heading_rad, half);
            if d < best.min_m {
                best = Clearance {
                    min_m: d,
                    nearest: Some(i),
                };
            }
        }
        best
    }

    /// Brightness factor of the ground at `p` from the shadows (product over covering discs).
    pub fn shadow_factor(&self, p: [f64; 2]) -> f64 {
        self.shadows
            .iter()
            .filter(|s| {
                (p[0] - s.center[0]).powi(2) + (p[1] - s.center[1]).powi(2) <= s.radius_m.powi(2)
            })
            .map(|s| s.brightness)
            .product()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(obstacles: Vec<Obstacle>) -> World {
        World {
            track: Track::from_points(&[[0.0, 0.0], [5.0, 0.0]], 0.35, [0, 0, 255]).unwrap(),
            obstacles,
            shadows: vec![],
            ground: Ground::default(),
        }
    }

    #[test]
    fn ray_hits_cylinder_at_analytic_distance() {
        let o = Obstacle::cylinder(ObstacleKind::Obstacle, [1000.0, 3.0], 0.2).unwrap();
        let d = o.cast_ray([1000.0, 0.0], [0.0, 1.0], 30.0).unwrap();
        assert!((d - 2.9).abs() < 1e-5, "{d}");
        // Grazing miss.
        assert!(o.cast_ray([1000.11, 0.0], [0.0, 1.0], 30.0).is_none());
        // Behind the origin and beyond max range.
        assert!(o.cast_ray([1000.0, 0.0], [0.0, -1.0], 30.0).is_none());
        assert!(o.cast_ray([1000.0, 0.0], [0.0, 1.0], 2.0).is_none());
    }

    #[test]
    fn ray_hits_polygon() {
        let o = Obstacle::polygon(
            ObstacleKind::Block,
            &[[2.0, -1.0], [3.0, -1.0], [3.0, 1.0], [2.0, 1.0], [2.5, 0.0]],
        )
        .unwrap();
        // The interior point is dropped by the hull.
        assert_eq!(o.world_vertices().count(), 4);
        let d = o.cast_ray([0.0, 0.5], [1.0, 0.0], 30.0).unwrap();
        assert!((d - 2.0).abs() < 1e-5, "{d}");
        assert!(
            Obstacle::polygon(ObstacleKind::Block, &[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_err()
        );
    }

    #[test]
    fn footprint_clearance_against_circle_is_exact() {
        // Robot at origin heading +x: rectangle x ∈ [-0.15, 0.15], y ∈ [-0.225, 0.225].
        let w = world(vec![
            Obstacle::cylinder(ObstacleKind::Obstacle, [0.5, 0.0], 0.2).unwrap(),
            Obstacle::cylinder(ObstacleKind::Obstacle, [0.0, 1.0], 0.2).unwrap(),
        ]);
        let c = w.clearance([0.0, 0.0], 0.0, 0.30, 0.45);
        assert!((c.min_m - 0.25).abs() < 1e-6, "{c:?}");
        assert_eq!(c.nearest, Some(0));
        assert!(!c.collided());
        // Turned 90°, the long side (0.45) now faces +x: clearance 0.5 - 0.225 - 0.1.
        let c = w.clearance([0.0, 0.0], std::f64::consts::FRAC_PI_2, 0.30, 0.45);
        assert!((c.min_m - 0.175).abs() < 1e-6, "{c:?}");
        // Corner case: the obstacle at the rectangle's corner diagonal.
        let w2 = world(vec![
            Obstacle::cylinder(ObstacleKind::Obstacle, [0.15 + 0.3, 0.225 + 0.4], 0.2).unwrap(),
        ]);
        let c = w2.clearance([0.0, 0.0], 0.0, 0.30, 0.45);
        assert!((c.min_m - 0.4).abs() < 1e-5, "{c:?}");
        // Overlap.
        let c = w.clearance([0.4, 0.0], 0.0, 0.30, 0.45);
        assert!(c.collided());
        assert_eq!(
            world(vec![]).clearance([0.0, 0.0], 0.0, 0.3, 0.45).min_m,
            f64::INFINITY
        );
    }

    #[test]
    fn shadows_multiply() {
        let mut w = world(vec![]);
        w.shadows = vec![
            Shadow {
                center: [0.0, 0.0],
                radius_m: 1.0,
                brightness: 0.5,
            },
            Shadow {
                center: [0.5, 0.0],
                radius_m: 1.0,
                brightness: 0.5,
            },
        ];
        assert_eq!(w.shadow_factor([0.2, 0.0]), 0.25);
        assert_eq!(w.shadow_factor([-0.9, 0.0]), 0.5);
        assert_eq!(w.shadow_factor([5.0, 0.0]), 1.0);
    }
}
