//! Camera model (paper §2.2): pinhole intrinsics, Brown–Conrady ("plumb bob") distortion, and the
//! camera's mounting on the robot, so that a pixel becomes a point on the ground and back.
//!
//! Conventions, fixed here once for the whole product:
//! * **Intrinsics are OpenCV-style**: `K = [fx s cx; 0 fy cy; 0 0 1]`, principal point **0-based**
//!   (the centre of the top-left pixel is (0, 0)), pixel `u` to the right, `v` down.
//!   [`Intrinsics::from_matlab_intrinsic_matrix`] is the *one* place where the paper's MATLAB form
//!   (Eq. 6: the printed matrix is Kᵀ, principal point 1-based) is converted.
//! * **Distortion** acts on normalised coordinates (x, y) = ((u−cx−s·y)/fx, (v−cy)/fy), r² = x²+y²:
//!   x_d = x(1+k1r²+k2r⁴+k3r⁶) + 2p1xy + p2(r²+2x²), y_d = y(1+k1r²+k2r⁴+k3r⁶) + p1(r²+2y²) + 2p2xy
//!   (MATLAB `RadialDistortion = [k1 k2 k3]`, `TangentialDistortion = [p1 p2]`, Eq. 7–8; OpenCV and
//!   ROS `plumb_bob` order `D = [k1 k2 p1 p2 k3]`).
//! * **Robot frame** (REP-103): x forward, y left, z up, origin on the ground under `base_link`.
//!   The camera sits at (`x_m`, `y_m`, `height_m`), looks forward along +x, tilted down by
//!   `pitch_rad` (positive = looking down), no roll or yaw. Optical frame: z forward, x right, y down.
//! * **Resizing**: intrinsics scale with the frame (`fx·sx`, `cx' = (cx+½)·sx − ½`, the pixel-centre
//!   rule for a 0-based principal point); distortion is in normalised coordinates and does not change.

use crate::math::{Point2, Real};
use serde::{Deserialize, Serialize};

/// Why a camera description cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// A parameter is out of range (non-finite, non-positive focal length, zero size...).
    #[error("camera: `{field}` {reason}")]
    Invalid {
        /// Which parameter.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A distortion model other than plumb bob (Brown–Conrady with k1, k2, p1, p2, k3).
    #[error("camera: distortion model `{0}` is not supported (only plumb_bob)")]
    UnsupportedModel(String),
    /// A calibration document (OpenCV / ROS YAML) could not be read.
    #[error("camera YAML line {line}: {reason}")]
    Yaml {
        /// 1-based line of the problem (0: whole document).
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

fn invalid(field: &'static str, reason: impl Into<String>) -> CameraError {
    CameraError::Invalid {
        field,
        reason: reason.into(),
    }
}

/// Pinhole intrinsics in OpenCV convention (0-based principal point, pixels).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along u (px).
    pub fx_px: Real,
    /// Focal length along v (px).
    pub fy_px: Real,
    /// Principal point u, 0-based (px).
    pub cx_px: Real,
    /// Principal point v, 0-based (px).
    pub cy_px: Real,
    /// Skew `K[0][1]` (px); MATLAB's `IntrinsicMatrix(2,1)`, 0 for OpenCV/ROS calibrations.
    pub skew_px: Real,
}

impl Intrinsics {
    /// **The one conversion from the paper's MATLAB layout** (Eq. 6, legacy
    /// `cameraParameters.IntrinsicMatrix`): the printed matrix is
    /// `Kᵀ = [fx 0 0; s fy 0; cx cy 1]` with a **1-based** principal point, so
    /// `fx = A[0][0]`, `s = A[1][0]`, `fy = A[1][1]`, `cx = A[2][0] − 1`, `cy = A[2][1] − 1`
    /// (what MATLAB's `cameraIntrinsicsToOpenCV` does). Rows of `a` are the printed rows.
    pub fn from_matlab_intrinsic_matrix(a: [[Real; 3]; 3]) -> Result<Intrinsics, CameraError> {
        let zeros_ok = a[0][1] == 0.0 && a[0][2] == 0.0 && a[1][2] == 0.0 && a[2][2] == 1.0;
        if !zeros_ok {
            return Err(invalid(
                "intrinsic_matrix",
                "not in MATLAB layout [fx 0 0; s fy 0; cx cy 1] (is it K rather than Kᵀ?)",
            ));
        }
        let k = Intrinsics {
            fx_px: a[0][0],
            fy_px: a[1][1],
            cx_px: a[2][0] - 1.0,
            cy_px: a[2][1] - 1.0,
            skew_px: a[1][0],
        };
        k.validate()?;
        Ok(k)
    }

    /// From a row-major OpenCV / ROS `K = [fx s cx; 0 fy cy; 0 0 1]` (0-based principal point).
    pub fn from_k_row_major(k: [Real; 9]) -> Result<Intrinsics, CameraError> {
        if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
            return Err(invalid(
                "K",
                "not of the form [fx s cx; 0 fy cy; 0 0 1] (is it the transposed MATLAB matrix?)",
            ));
        }
        let out = Intrinsics {
            fx_px: k[0],
            fy_px: k[4],
            cx_px: k[2],
            cy_px: k[5],
            skew_px: k[1],
        };
        out.validate()?;
        Ok(out)
    }

    /// Row-major `K` (OpenCV / ROS layout).
    pub fn k_row_major(&self) -> [Real; 9] {
        [
            self.fx_px,
            self.skew_px,
            self.cx_px,
            0.0,
            self.fy_px,
            self.cy_px,
            0.0,
            0.0,
            1.0,
        ]
    }

    /// Checks focal lengths > 0 and all values finite.
    pub fn validate(&self) -> Result<(), CameraError> {
        for (name, v) in [
            ("fx_px", self.fx_px),
            ("fy_px", self.fy_px),
            ("cx_px", self.cx_px),
            ("cy_px", self.cy_px),
            ("skew_px", self.skew_px),
        ] {
            if !v.is_finite() {
                return Err(invalid(name, format!("must be finite, got {v}")));
            }
        }
        if self.fx_px <= 0.0 {
            return Err(invalid("fx_px", format!("must be > 0, got {}", self.fx_px)));
        }
        if self.fy_px <= 0.0 {
            return Err(invalid("fy_px", format!("must be > 0, got {}", self.fy_px)));
        }
        Ok(())
    }

    /// Intrinsics for the same camera after resizing the frame by `sx`, `sy` (new/old size).
    pub fn scaled(&self, sx: Real, sy: Real) -> Intrinsics {
        Intrinsics {
            fx_px: self.fx_px * sx,
            fy_px: self.fy_px * sy,
            cx_px: (self.cx_px + 0.5) * sx - 0.5,
            cy_px: (self.cy_px + 0.5) * sy - 0.5,
            skew_px: self.skew_px * sx,
        }
    }
}

/// Brown–Conrady ("plumb bob") lens distortion coefficients (Eq. 7–8).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial r² coefficient.
    pub k1: Real,
    /// Radial r⁴ coefficient.
    pub k2: Real,
    /// Radial r⁶ coefficient.
    pub k3: Real,
    /// Tangential coefficient p1.
    pub p1: Real,
    /// Tangential coefficient p2.
    pub p2: Real,
}

impl Distortion {
    /// From MATLAB's `RadialDistortion` (2 or 3 values; 2 implies k3 = 0) and
    /// `TangentialDistortion = [p1 p2]` (Eq. 7–8).
    pub fn from_matlab(radial: &[Real], tangential: [Real; 2]) -> Result<Distortion, CameraError> {
        let (k1, k2, k3) = match *radial {
            [k1, k2] => (k1, k2, 0.0),
            [k1, k2, k3] => (k1, k2, k3),
            _ => {
                return Err(invalid(
                    "radial_distortion",
                    format!("needs 2 or 3 values, got {}", radial.len()),
                ));
            }
        };
        let d = Distortion {
            k1,
            k2,
            k3,
            p1: tangential[0],
            p2: tangential[1],
        };
        d.validate()?;
        Ok(d)
    }

    /// From OpenCV / ROS `plumb_bob` order `D = [k1 k2 p1 p2 (k3)]` (4 or 5 values; an empty `D`
    /// means no distortion, as ROS publishes for rectified cameras).
    pub fn from_plumb_bob(d: &[Real]) -> Result<Distortion, CameraError> {
        let out = match *d {
            [] => Distortion::default(),
            [k1, k2, p1, p2] => Distortion {
                k1,
                k2,
                k3: 0.0,
                p1,
                p2,
            },
            [k1, k2, p1, p2, k3] => Distortion { k1, k2, k3, p1, p2 },
            _ => {
                return Err(invalid(
                    "D",
                    format!("plumb_bob needs 0, 4 or 5 coefficients, got {}", d.len()),
                ));
            }
        };
        out.validate()?;
        Ok(out)
    }

    /// Coefficients in OpenCV / ROS order `[k1, k2, p1, p2, k3]`.
    pub fn plumb_bob(&self) -> [Real; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Checks all coefficients are finite.
    pub fn validate(&self) -> Result<(), CameraError> {
        for (name, v) in [
            ("k1", self.k1),
            ("k2", self.k2),
            ("k3", self.k3),
            ("p1", self.p1),
            ("p2", self.p2),
        ] {
            if !v.is_finite() {
                return Err(invalid(name, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.plumb_bob().iter().all(|&c| c == 0.0)
    }

    /// Applies the distortion to a normalised point (the forward model, used by renderers).
    pub fn distort(&self, x: Real, y: Real) -> (Real, Real) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }

    /// Inverts [`Distortion::distort`] by fixed-point iteration (OpenCV `undistortPoints` scheme,
    /// a fixed 20 iterations so the result is deterministic). Returns `None` if the iteration
    /// leaves the model's valid region (diverges or becomes non-finite).
    pub fn undistort(&self, xd: Real, yd: Real) -> Option<(Real, Real)> {
        if self.is_zero() {
            return Some((xd, yd));
        }
        let (mut x, mut y) = (xd, yd);
        for _ in 0..20 {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            if !(radial.is_finite() && radial > 0.0) {
                return None;
            }
            let dx = 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
            let dy = self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
            x = (xd - dx) / radial;
            y = (yd - dy) / radial;
        }
        let (cx, cy) = self.distort(x, y);
        let err = ((cx - xd).powi(2) + (cy - yd).powi(2)).sqrt();
        (x.is_finite() && y.is_finite() && err < 1e-6).then_some((x, y))
    }
}

/// Where the camera sits on the robot (robot frame, REP-103).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mounting {
    /// Optical centre height above the ground (m, > 0).
    pub height_m: Real,
    /// Downward tilt of the optical axis below the horizontal (rad, in (0, π/2]).
    pub pitch_rad: Real,
    /// Optical centre ahead of the robot origin (m).
    pub x_m: Real,
    /// Optical centre left of the robot origin (m).
    pub y_m: Real,
}

impl Mounting {
    /// Checks height > 0 and pitch in (0, π/2].
    pub fn validate(&self) -> Result<(), CameraError> {
        if !(self.height_m.is_finite() && self.height_m > 0.0) {
            return Err(invalid(
                "height_m",
                format!("must be > 0, got {}", self.height_m),
            ));
        }
        if !(self.pitch_rad > 0.0 && self.pitch_rad <= std::f64::consts::FRAC_PI_2) {
            return Err(invalid(
                "pitch_rad",
                format!("must be in (0, π/2], got {}", self.pitch_rad),
            ));
        }
        if !self.x_m.is_finite() || !self.y_m.is_finite() {
            return Err(invalid("x_m/y_m", "must be finite"));
        }
        Ok(())
    }
}

/// The paper's MATLAB intrinsic matrix (Eq. 6) as printed (Kᵀ, 1-based principal point).
pub const PAPER_MATLAB_INTRINSIC_MATRIX: [[Real; 3]; 3] = [
    [2.8075e3, 0.0, 0.0],
    [8.8390, 2.8217e3, 0.0],
    [802.8544, 650.4047, 1.0],
];
/// The paper's radial distortion `[k1 k2 k3]` (Eq. 7).
pub const PAPER_RADIAL_DISTORTION: [Real; 3] = [-0.0418, -0.01981, 0.7706];
/// The paper's tangential distortion `[p1 p2]` (Eq. 8).
pub const PAPER_TANGENTIAL_DISTORTION: [Real; 2] = [0.0024, 0.0023];
/// Frame size the paper's calibration belongs to (principal point ≈ (801.9, 649.4), the
/// "1600×1300-class" resolution).
pub const PAPER_FRAME_SIZE_PX: (u32, u32) = (1600, 1300);

/// A calibrated camera mounted on the robot, for one frame size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Frame width the intrinsics belong to (px).
    pub width_px: u32,
    /// Frame height the intrinsics belong to (px).
    pub height_px: u32,
    /// Pinhole intrinsics (OpenCV convention).
    pub intrinsics: Intrinsics,
    /// Lens distortion.
    pub distortion: Distortion,
    /// Pose on the robot.
    pub mounting: Mounting,
}

impl CameraModel {
    /// Builds and validates a model.
    pub fn new(
        width_px: u32,
        height_px: u32,
        intrinsics: Intrinsics,
        distortion: Distortion,
        mounting: Mounting,
    ) -> Result<CameraModel, CameraError> {
        if width_px == 0 || height_px == 0 {
            return Err(invalid(
                "width_px/height_px",
                format!("frame size must be non-zero, got {width_px}x{height_px}"),
            ));
        }
        intrinsics.validate()?;
        distortion.validate()?;
        mounting.validate()?;
        Ok(CameraModel {
            width_px,
            height_px,
            intrinsics,
            distortion,
            mounting,
        })
    }

    /// The paper's calibration (Eq. 6–8) at 1600×1300 with the given mounting.
    pub fn paper(mounting: Mounting) -> CameraModel {
        let k = Intrinsics::from_matlab_intrinsic_matrix(PAPER_MATLAB_INTRINSIC_MATRIX)
            .expect("paper intrinsics are valid");
        let d = Distortion::from_matlab(&PAPER_RADIAL_DISTORTION, PAPER_TANGENTIAL_DISTORTION)
            .expect("paper distortion is valid");
        CameraModel {
            width_px: PAPER_FRAME_SIZE_PX.0,
            height_px: PAPER_FRAME_SIZE_PX.1,
            intrinsics: k,
            distortion: d,
            mounting,
        }
    }

    /// From a ROS `sensor_msgs/CameraInfo` (`K` row-major, `D`, `distortion_model`). Only
    /// `plumb_bob` (or an empty model with empty `D`) is accepted.
    pub fn from_camera_info(
        width_px: u32,
        height_px: u32,
        k: [Real; 9],
        d: &[Real],
        distortion_model: &str,
        mounting: Mounting,
    ) -> Result<CameraModel, CameraError> {
        let model_ok =
            distortion_model == "plumb_bob" || (distortion_model.is_empty() && d.is_empty());
        if !model_ok {
            return Err(CameraError::UnsupportedModel(distortion_model.to_string()));
        }
        CameraModel::new(
            width_px,
            height_px,
            Intrinsics::from_k_row_major(k)?,
            Distortion::from_plumb_bob(d)?,
            mounting,
        )
    }

    /// From an OpenCV `FileStorage` YAML (`%YAML:1.0`, `camera_matrix: !!opencv-matrix`,
    /// `distortion_coefficients`, `image_width`, `image_height`) or the ROS
    /// `camera_calibration_parsers` YAML (same keys, plain mappings, optional
    /// `distortion_model`). Only these keys are read; `data: [...]` may span lines.
    pub fn from_opencv_yaml(text: &str, mounting: Mounting) -> Result<CameraModel, CameraError> {
        let doc = yaml_lite::parse(text)?;
        let width = doc.int("image_width")?;
        let height = doc.int("image_height")?;
        let (km, kline) = doc.matrix("camera_matrix")?;
        if km.len() != 9 {
            return Err(CameraError::Yaml {
                line: kline,
                reason: format!("camera_matrix needs 9 values, got {}", km.len()),
            });
        }
        let (dm, _) = doc.matrix("distortion_coefficients")?;
        if let Some(model) = doc.scalar("distortion_model")
            && model != "plumb_bob"
        {
            return Err(CameraError::UnsupportedModel(model.to_string()));
        }
        let mut k = [0.0; 9];
        k.copy_from_slice(&km);
        let to_u32 = |v: i64, f: &'static str| {
            u32::try_from(v).map_err(|_| invalid(f, format!("out of range: {v}")))
        };
        CameraModel::new(
            to_u32(width, "image_width")?,
            to_u32(height, "image_height")?,
            Intrinsics::from_k_row_major(k)?,
            Distortion::from_plumb_bob(&dm)?,
            mounting,
        )
    }

    /// The same camera for a frame resized to `width_px` × `height_px` (same field of view).
    pub fn scaled_to(&self, width_px: u32, height_px: u32) -> CameraModel {
        if width_px == self.width_px && height_px == self.height_px {
            return *self;
        }
        let sx = Real::from(width_px) / Real::from(self.width_px);
        let sy = Real::from(height_px) / Real::from(self.height_px);
        CameraModel {
            width_px,
            height_px,
            intrinsics: self.intrinsics.scaled(sx, sy),
            ..*self
        }
    }

    /// The same camera without lens distortion (what an undistorted frame shows).
    pub fn undistorted(&self) -> CameraModel {
        CameraModel {
            distortion: Distortion::default(),
            ..*self
        }
    }

    /// Pixel (u, v) (0-based, distorted as the lens delivers it) -> normalised undistorted
    /// coordinates (x, y) on the z = 1 plane of the optical frame.
    pub fn pixel_to_normalized(&self, u: Real, v: Real) -> Option<(Real, Real)> {
        let k = &self.intrinsics;
        let yd = (v - k.cy_px) / k.fy_px;
        let xd = (u - k.cx_px - k.skew_px * yd) / k.fx_px;
        self.distortion.undistort(xd, yd)
    }

    /// Normalised undistorted coordinates -> pixel (applies the lens distortion).
    pub fn normalized_to_pixel(&self, x: Real, y: Real) -> (Real, Real) {
        let (xd, yd) = self.distortion.distort(x, y);
        let k = &self.intrinsics;
        (
            k.fx_px * xd + k.skew_px * yd + k.cx_px,
            k.fy_px * yd + k.cy_px,
        )
    }

    /// Undistorts a pixel: where it would be seen by the same camera without lens distortion.
    pub fn undistort_pixel(&self, u: Real, v: Real) -> Option<(Real, Real)> {
        let (x, y) = self.pixel_to_normalized(u, v)?;
        Some(self.undistorted().normalized_to_pixel(x, y))
    }

    /// Unit axes of the optical frame expressed in the robot frame: (right, down, forward).
    fn optical_axes(&self) -> ([Real; 3], [Real; 3], [Real; 3]) {
        let (s, c) = self.mounting.pitch_rad.sin_cos();
        let right = [0.0, -1.0, 0.0];
        let down = [-s, 0.0, -c];
        let forward = [c, 0.0, -s];
        (right, down, forward)
    }

    /// Ground point (robot frame, z = 0) seen at pixel (u, v), or `None` if the pixel's ray does
    /// not reach the ground ahead of the camera (at or above the horizon, or outside the
    /// distortion model's valid region).
    pub fn pixel_to_ground(&self, u: Real, v: Real) -> Option<Point2> {
        let (x, y) = self.pixel_to_normalized(u, v)?;
        self.normalized_to_ground(x, y)
    }

    /// Ground point seen along the undistorted normalised ray (x, y, 1).
    pub fn normalized_to_ground(&self, x: Real, y: Real) -> Option<Point2> {
        let (r, d, f) = self.optical_axes();
        let dir = [
            x * r[0] + y * d[0] + f[0],
            x * r[1] + y * d[1] + f[1],
            x * r[2] + y * d[2] + f[2],
        ];
        // The ray must go down; 1e-9 keeps points at the horizon (infinitely far) out.
        if dir[2] >= -1e-9 {
            return None;
        }
        let t = self.mounting.height_m / -dir[2];
        let p = Point2::new(
            self.mounting.x_m + t * dir[0],
            self.mounting.y_m + t * dir[1],
        );
        (p.x.is_finite() && p.y.is_finite()).then_some(p)
    }

    /// Pixel (u, v) (with lens distortion) at which the ground point `p` (robot frame) is seen, or
    /// `None` if it is behind the camera. The pixel may lie outside the frame.
    pub fn ground_to_pixel(&self, p: Point2) -> Option<(Real, Real)> {
        let (x, y) = self.ground_to_normalized(p)?;
        Some(self.normalized_to_pixel(x, y))
    }

    /// Ground point -> undistorted normalised coordinates, `None` if behind the camera.
    pub fn ground_to_normalized(&self, p: Point2) -> Option<(Real, Real)> {
        let (r, d, f) = self.optical_axes();
        let v = [
            p.x - self.mounting.x_m,
            p.y - self.mounting.y_m,
            -self.mounting.height_m,
        ];
        let dot = |a: [Real; 3]| a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
        let zc = dot(f);
        if zc.is_nan() || zc <= 1e-9 {
            return None;
        }
        Some((dot(r) / zc, dot(d) / zc))
    }

    /// Width in pixels that a ground-plane strip `width_m` wide, centred ahead of the robot and
    /// crossing the image row `v`, covers on that row (the expected track width in pixels).
    /// `None` if row `v` does not see the ground.
    pub fn ground_width_px_at_row(&self, v: Real, width_m: Real) -> Option<Real> {
        let u = self.intrinsics.cx_px;
        let g = self.pixel_to_ground(u, v)?;
        let (ul, _) = self.ground_to_pixel(Point2::new(g.x, self.mounting.y_m + width_m / 2.0))?;
        let (ur, _) = self.ground_to_pixel(Point2::new(g.x, self.mounting.y_m - width_m / 2.0))?;
        Some((ur - ul).abs())
    }
}

/// The `[vision.camera]` config section: the calibration in OpenCV convention (0-based principal
/// point) for the frame size it was made at, and the mounting. The default is the paper's
/// calibration (Eq. 6–8, converted by [`Intrinsics::from_matlab_intrinsic_matrix`]) at 1600×1300;
/// the mounting is ours (the paper gives none): 0.5 m high, 30° down, 0.15 m ahead of the robot
/// origin (the front edge of the 0.30 m robot), on the centre line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Frame width of the calibration (px); frames of other sizes scale the intrinsics.
    pub width_px: u32,
    /// Frame height of the calibration (px).
    pub height_px: u32,
    /// Focal length along u (px).
    pub fx_px: Real,
    /// Focal length along v (px).
    pub fy_px: Real,
    /// Principal point u, 0-based (px).
    pub cx_px: Real,
    /// Principal point v, 0-based (px).
    pub cy_px: Real,
    /// Skew (px).
    pub skew_px: Real,
    /// Radial distortion k1.
    pub k1: Real,
    /// Radial distortion k2.
    pub k2: Real,
    /// Radial distortion k3.
    pub k3: Real,
    /// Tangential distortion p1.
    pub p1: Real,
    /// Tangential distortion p2.
    pub p2: Real,
    /// Optical centre height above ground (m).
    pub height_m: Real,
    /// Downward tilt of the optical axis (degrees, in (0, 90]).
    pub pitch_deg: Real,
    /// Optical centre ahead of the robot origin (m).
    pub x_m: Real,
    /// Optical centre left of the robot origin (m).
    pub y_m: Real,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig::from_model(&CameraModel::paper(Mounting {
            height_m: 0.5,
            pitch_rad: 30f64.to_radians(),
            x_m: 0.15,
            y_m: 0.0,
        }))
    }
}

impl CameraConfig {
    /// The config section describing `m` (pitch written in degrees).
    pub fn from_model(m: &CameraModel) -> CameraConfig {
        CameraConfig {
            width_px: m.width_px,
            height_px: m.height_px,
            fx_px: m.intrinsics.fx_px,
            fy_px: m.intrinsics.fy_px,
            cx_px: m.intrinsics.cx_px,
            cy_px: m.intrinsics.cy_px,
            skew_px: m.intrinsics.skew_px,
            k1: m.distortion.k1,
            k2: m.distortion.k2,
            k3: m.distortion.k3,
            p1: m.distortion.p1,
            p2: m.distortion.p2,
            height_m: m.mounting.height_m,
            pitch_deg: m.mounting.pitch_rad.to_degrees(),
            x_m: m.mounting.x_m,
            y_m: m.mounting.y_m,
        }
    }

    /// The camera model this section describes (validated).
    pub fn model(&self) -> Result<CameraModel, CameraError> {
        CameraModel::new(
            self.width_px,
            self.height_px,
            Intrinsics {
                fx_px: self.fx_px,
                fy_px: self.fy_px,
                cx_px: self.cx_px,
                cy_px: self.cy_px,
                skew_px: self.skew_px,
            },
            Distortion {
                k1: self.k1,
                k2: self.k2,
                k3: self.k3,
                p1: self.p1,
                p2: self.p2,
            },
            Mounting {
                height_m: self.height_m,
                pitch_rad: self.pitch_deg.to_radians(),
                x_m: self.x_m,
                y_m: self.y_m,
            },
        )
    }
}

/// A precomputed map that undistorts whole frames: for each pixel of the undistorted output
/// (same intrinsics, no distortion) the source position in the distorted input in 1/256 px,
/// applied with bilinear interpolation in integer arithmetic (deterministic).
#[derive(Debug, Clone, PartialEq)]
pub struct UndistortMap {
    width_px: u32,
    height_px: u32,
    /// Per output pixel: source (u, v) in 1/256 px, or `i32::MIN` when it falls outside.
    src: Vec<(i32, i32)>,
}

impl UndistortMap {
    /// Builds the map for `camera` at its own frame size.
    pub fn new(camera: &CameraModel) -> UndistortMap {
        let (w, h) = (camera.width_px, camera.height_px);
        let ideal = camera.undistorted();
        let mut src = Vec::with_capacity(w as usize * h as usize);
        let k = &ideal.intrinsics;
        for v in 0..h {
            for u in 0..w {
                let y = (Real::from(v) - k.cy_px) / k.fy_px;
                let x = (Real::from(u) - k.cx_px - k.skew_px * y) / k.fx_px;
                let (su, sv) = camera.normalized_to_pixel(x, y);
                let inside =
                    su >= 0.0 && sv >= 0.0 && su <= Real::from(w - 1) && sv <= Real::from(h - 1);
                if inside {
                    src.push(((su * 256.0).round() as i32, (sv * 256.0).round() as i32));
                } else {
                    src.push((i32::MIN, i32::MIN));
                }
            }
        }
        UndistortMap {
            width_px: w,
            height_px: h,
            src,
        }
    }

    /// Frame size the map belongs to.
    pub fn size_px(&self) -> (u32, u32) {
        (self.width_px, self.height_px)
    }

    /// Remaps an interleaved 8-bit image with `channels` bytes per pixel and row `stride` into a
    /// packed `dst` (`width·channels` per row). Pixels whose source lies outside become 0.
    /// Returns `false` (and writes nothing) if the buffers do not fit the map's size.
    pub fn remap(&self, src: &[u8], stride: usize, channels: usize, dst: &mut [u8]) -> bool {
        let (w, h) = (self.width_px as usize, self.height_px as usize);
        if w == 0 || h == 0 || self.src.len() != w * h {
            return false;
        }
        let row = w * channels;
        let need = stride.saturating_mul(h - 1).saturating_add(row);
        if channels == 0 || stride < row || src.len() < need || dst.len() < row * h {
            return false;
        }
        for (i, &(su, sv)) in self.src.iter().enumerate() {
            let out = &mut dst[i * channels..(i + 1) * channels];
            if su == i32::MIN {
                out.fill(0);
                continue;
            }
            let (u0, v0) = ((su >> 8) as usize, (sv >> 8) as usize);
            let (fu, fv) = ((su & 255) as u32, (sv & 255) as u32);
            let u1 = (u0 + 1).min(w - 1);
            let v1 = (v0 + 1).min(h - 1);
            for (c, o) in out.iter_mut().enumerate() {
                let p = |u: usize, v: usize| u32::from(src[v * stride + u * channels + c]);
                let top = p(u0, v0) * (256 - fu) + p(u1, v0) * fu;
                let bot = p(u0, v1) * (256 - fu) + p(u1, v1) * fu;
                *o = ((top * (256 - fv) + bot * fv + (1 << 15)) >> 16) as u8;
            }
        }
        true
    }
}

/// The small subset of YAML that OpenCV `FileStorage` and ROS `camera_calibration_parsers` write:
/// top-level `key: value` lines and one level of nested `rows/cols/dt/data` mappings, with
/// `data: [ ... ]` possibly spanning several lines. Enough to read calibration files, no more.
mod yaml_lite {
    use super::CameraError;

    pub(super) struct Doc {
        /// (top-level key, nested key or "", value text, 1-based line)
        entries: Vec<(String, String, String, usize)>,
    }

    fn err(line: usize, reason: impl Into<String>) -> CameraError {
        CameraError::Yaml {
            line,
            reason: reason.into(),
        }
    }

    pub(super) fn parse(text: &str) -> Result<Doc, CameraError> {
        let mut entries = Vec::new();
        let mut top = String::new();
        let mut lines = text.lines().enumerate().peekable();
        while let Some((i, raw)) = lines.next() {
            let lineno = i + 1;
            let line = raw.split('#').next().unwrap_or("");
            if line.trim().is_empty() || line.starts_with('%') || line.trim() == "---" {
                continue;
            }
            let indented = line.starts_with(' ') || line.starts_with('\t');
            let Some((key, value)) = line.split_once(':') else {
                return Err(err(
                    lineno,
                    format!("expected `key: value`, got `{}`", line.trim()),
                ));
            };
            let key = key.trim().to_string();
            let mut value = value.trim().to_string();
            if value.starts_with('[') {
                while !value.contains(']') {
                    let Some((_, more)) = lines.next() else {
                        return Err(err(lineno, "unterminated `[` list"));
                    };
                    value.push(' ');
                    value.push_str(more.trim());
                }
            }
            if indented {
                if top.is_empty() {
                    return Err(err(lineno, "indented key without a parent"));
                }
                entries.push((top.clone(), key, value, lineno));
            } else {
                top = key.clone();
                entries.push((key, String::new(), value, lineno));
            }
        }
        Ok(Doc { entries })
    }

    impl Doc {
        pub(super) fn scalar(&self, key: &str) -> Option<&str> {
            self.entries
                .iter()
                .find(|e| e.0 == key && e.1.is_empty())
                .map(|e| e.2.trim_matches(|c| c == '"' || c == '\''))
        }

        pub(super) fn int(&self, key: &str) -> Result<i64, CameraError> {
            let e = self
                .entries
                .iter()
                .find(|e| e.0 == key && e.1.is_empty())
                .ok_or_else(|| err(0, format!("missing `{key}`")))?;
            e.2.parse()
                .map_err(|_| err(e.3, format!("`{key}` is not an integer: `{}`", e.2)))
        }

        pub(super) fn matrix(&self, key: &str) -> Result<(Vec<f64>, usize), CameraError> {
            let e = self
                .entries
                .iter()
                .find(|e| e.0 == key && e.1 == "data")
                .ok_or_else(|| err(0, format!("missing `{key}.data`")))?;
            let inner = e.2.trim();
            let inner = inner
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .ok_or_else(|| err(e.3, format!("`{key}.data` is not a `[...]` list")))?;
            let mut out = Vec::new();
            for tok in inner.split(',').map(str::trim).filter(|t| !t.is_empty()) {
                let v: f64 = tok
                    .parse()
                    .map_err(|_| err(e.3, format!("`{key}.data`: `{tok}` is not a number")))?;
                out.push(v);
            }
            if let Some(r) = self.entries.iter().find(|x| x.0 == key && x.1 == "rows") {
                let c = self.entries.iter().find(|x| x.0 == key && x.1 == "cols");
                let rows: usize =
                    r.2.parse()
                        .map_err(|_| err(r.3, "rows is not an integer"))?;
                let cols: usize = match c {
                    Some(c) => {
                        c.2.parse()
                            .map_err(|_| err(c.3, "cols is not an integer"))?
                    }
                    None => 1,
                };
                if rows.checked_mul(cols) != Some(out.len()) {
                    return Err(err(
                        e.3,
                        format!(
                            "`{key}`: rows×cols = {rows}×{cols} but {} values",
                            out.len()
                        ),
                    ));
                }
            }
            Ok((out, e.3))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mount() -> Mounting {
        Mounting {
            height_m: 0.5,
            pitch_rad: 30f64.to_radians(),
            x_m: 0.15,
            y_m: 0.0,
        }
    }

    #[test]
    fn matlab_form_is_transposed_and_one_based() {
        let k = Intrinsics::from_matlab_intrinsic_matrix(PAPER_MATLAB_INTRINSIC_MATRIX).unwrap();
        assert_eq!(k.fx_px, 2807.5);
        assert_eq!(k.fy_px, 2821.7);
        assert_eq!(k.skew_px, 8.8390);
        assert!((k.cx_px - 801.8544).abs() < 1e-9);
        assert!((k.cy_px - 649.4047).abs() < 1e-9);
        // Passing K instead of Kᵀ is caught.
        let kk = k.k_row_major();
        let as_rows = [
            [kk[0], kk[1], kk[2]],
            [kk[3], kk[4], kk[5]],
            [kk[6], kk[7], kk[8]],
        ];
        assert!(Intrinsics::from_matlab_intrinsic_matrix(as_rows).is_err());
    }

    #[test]
    fn plumb_bob_order_maps_to_fields() {
        let d = Distortion::from_plumb_bob(&[0.1, 0.2, 0.3, 0.4, 0.5]).unwrap();
        assert_eq!((d.k1, d.k2, d.p1, d.p2, d.k3), (0.1, 0.2, 0.3, 0.4, 0.5));
        assert!(Distortion::from_plumb_bob(&[0.1, 0.2, 0.3]).is_err());
        let m = Distortion::from_matlab(&[-0.0418, -0.01981], [0.0024, 0.0023]).unwrap();
        assert_eq!(m.k3, 0.0);
    }

    #[test]
    fn distortion_hand_value_and_inverse() {
        let d = Distortion {
            k1: 0.1,
            k2: 0.0,
            k3: 0.0,
            p1: 0.01,
            p2: 0.0,
        };
        // x=0.5, y=0: r2=0.25, radial=1.025 -> xd=0.5125, yd = p1*(r2) = 0.0025.
        let (xd, yd) = d.distort(0.5, 0.0);
        assert!((xd - 0.5125).abs() < 1e-12 && (yd - 0.0025).abs() < 1e-12);
        let (x, y) = d.undistort(xd, yd).unwrap();
        assert!((x - 0.5).abs() < 1e-9 && y.abs() < 1e-9);
        let paper = CameraModel::paper(mount());
        for &(u, v) in &[(0.0, 0.0), (1599.0, 1299.0), (800.0, 100.0), (10.0, 1200.0)] {
            let (x, y) = paper.pixel_to_normalized(u, v).unwrap();
            let (u2, v2) = paper.normalized_to_pixel(x, y);
            assert!(
                (u - u2).abs() < 1e-6 && (v - v2).abs() < 1e-6,
                "{u},{v} -> {u2},{v2}"
            );
        }
    }

    #[test]
    fn ground_projection_hand_values_and_round_trip() {
        // Ideal camera: principal ray hits the ground at h / tan(pitch) ahead of the camera.
        let k = Intrinsics {
            fx_px: 500.0,
            fy_px: 500.0,
            cx_px: 319.5,
            cy_px: 239.5,
            skew_px: 0.0,
        };
        let cam = CameraModel::new(640, 480, k, Distortion::default(), mount()).unwrap();
        let g = cam.pixel_to_ground(319.5, 239.5).unwrap();
        let expect = 0.15 + 0.5 / 30f64.to_radians().tan();
        assert!((g.x - expect).abs() < 1e-12 && g.y.abs() < 1e-12);
        // A pixel to the right of centre lies to the robot's right (y < 0).
        assert!(cam.pixel_to_ground(400.0, 239.5).unwrap().y < 0.0);
        // Rows at or above the horizon (pitch 30° => horizon at cy - f tan 30°) see no ground.
        let horizon_v = 239.5 - 500.0 * 30f64.to_radians().tan();
        assert!(cam.pixel_to_ground(319.5, horizon_v - 1.0).is_none());
        let paper = CameraModel::paper(mount());
        for &(x, y) in &[(1.0, 0.0), (1.2, 0.2), (0.8, -0.15), (1.5, 0.05)] {
            let (u, v) = paper.ground_to_pixel(Point2::new(x, y)).unwrap();
            let p = paper.pixel_to_ground(u, v).unwrap();
            assert!((p.x - x).abs() < 1e-6 && (p.y - y).abs() < 1e-6);
        }
        assert!(paper.ground_to_pixel(Point2::new(-2.0, 0.0)).is_none());
    }

    #[test]
    fn scaling_keeps_ground_points() {
        let paper = CameraModel::paper(mount());
        let half = paper.scaled_to(800, 650);
        assert_eq!(half.intrinsics.fx_px, 2807.5 / 2.0);
        assert!((half.intrinsics.cx_px - ((801.8544 + 0.5) / 2.0 - 0.5)).abs() < 1e-12);
        let p = Point2::new(1.1, 0.1);
        let (u, v) = paper.ground_to_pixel(p).unwrap();
        let (u2, v2) = half.ground_to_pixel(p).unwrap();
        assert!(((u + 0.5) / 2.0 - 0.5 - u2).abs() < 1e-9);
        assert!(((v + 0.5) / 2.0 - 0.5 - v2).abs() < 1e-9);
    }

    #[test]
    fn camera_info_and_yaml_loaders() {
        let k = [500.0, 0.0, 320.0, 0.0, 510.0, 240.0, 0.0, 0.0, 1.0];
        let d = [0.01, -0.02, 0.001, 0.002, 0.003];
        let a = CameraModel::from_camera_info(640, 480, k, &d, "plumb_bob", mount()).unwrap();
        assert_eq!(a.intrinsics.fy_px, 510.0);
        assert_eq!(a.distortion.k3, 0.003);
        assert!(matches!(
            CameraModel::from_camera_info(640, 480, k, &d, "equidistant", mount()),
            Err(CameraError::UnsupportedModel(_))
        ));
        let opencv = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 510.,\n       240., 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 1.0e-02, -0.02, 0.001, 0.002, 0.003 ]\n";
        let b = CameraModel::from_opencv_yaml(opencv, mount()).unwrap();
        assert_eq!(a, b);
        let ros = "image_width: 640\nimage_height: 480\ncamera_name: cam\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [500, 0, 320, 0, 510, 240, 0, 0, 1]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.01, -0.02, 0.001, 0.002, 0.003]\n";
        assert_eq!(CameraModel::from_opencv_yaml(ros, mount()).unwrap(), a);
        let bad = ros.replace("data: [500, 0, 320", "data: [500, 0");
        assert!(matches!(
            CameraModel::from_opencv_yaml(&bad, mount()),
            Err(CameraError::Yaml { .. })
        ));
        assert!(CameraModel::from_opencv_yaml("image_width: 640\n", mount()).is_err());
    }

    #[test]
    fn undistort_map_identity_without_distortion() {
        let k = Intrinsics {
            fx_px: 50.0,
            fy_px: 50.0,
            cx_px: 4.5,
            cy_px: 3.0,
            skew_px: 0.0,
        };
        let cam = CameraModel::new(10, 7, k, Distortion::default(), mount()).unwrap();
        let map = UndistortMap::new(&cam);
        let src: Vec<u8> = (0..10 * 7 * 3).map(|i| (i % 251) as u8).collect();
        let mut dst = vec![0; src.len()];
        assert!(map.remap(&src, 30, 3, &mut dst));
        assert_eq!(src, dst);
        assert!(!map.remap(&src[..20], 30, 3, &mut dst));
    }
}
