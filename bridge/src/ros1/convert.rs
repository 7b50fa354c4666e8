//! Conversions between ROS 1 messages and the controller's input/output types.
//!
//! Inputs borrow from the decoded message where the layouts agree (`LaserScan.ranges` is the
//! scan's `&[f32]`, `Image.data` the frame's bytes); a scan with a negative increment and
//! compressed images go through buffers owned by the converter and reused between messages.

use agrinav_controller::lidar::scan::ScanView;
use agrinav_controller::vision::frame::{FrameError, FrameView, PixelFormat};
use agrinav_lcm_types::ros1::{
    ColorRGBA, CompressedImage, Duration, Header, Image, LaserScan, Marker, MarkerArray, Point,
    Pose, Quaternion, Twist, Vector3,
};
use std::io::Cursor;
use thiserror::Error;

/// Why a `sensor_msgs/LaserScan` cannot become a controller scan.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScanConvertError {
    /// `angle_min` or `angle_increment` is NaN/inf, or the increment is 0.
    #[error("bad scan angles: angle_min {angle_min}, angle_increment {angle_increment}")]
    BadAngles {
        /// Given `angle_min`.
        angle_min: f32,
        /// Given `angle_increment`.
        angle_increment: f32,
    },
    /// No beams.
    #[error("scan has no ranges")]
    Empty,
    /// `intensities` is neither empty nor one per range.
    #[error("{intensities} intensities for {ranges} ranges")]
    IntensitiesLength {
        /// Number of ranges.
        ranges: usize,
        /// Number of intensities.
        intensities: usize,
    },
}

/// Why a `sensor_msgs/Image` or `CompressedImage` cannot become a controller frame.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ImageConvertError {
    /// An encoding other than rgb8, bgr8, mono8/8UC1, rgba8, bgra8.
    #[error("unsupported image encoding {0:?} (want rgb8, bgr8, mono8, rgba8 or bgra8)")]
    UnsupportedEncoding(String),
    /// Layout and buffer disagree.
    #[error(transparent)]
    Layout(#[from] FrameError),
    /// The compressed payload is neither JPEG nor PNG.
    #[error("compressed image format {0:?} is neither JPEG nor PNG")]
    UnsupportedFormat(String),
    /// The JPEG/PNG decoder failed (corrupt data, or larger than the decoder limits).
    #[error("decoding {format}: {message}")]
    Decode {
        /// jpeg or png.
        format: &'static str,
        /// The decoder's message.
        message: String,
    },
}

/// The pixel format of a ROS image encoding string.
pub fn pixel_format(encoding: &str) -> Result<PixelFormat, ImageConvertError> {
    Ok(match encoding {
        "rgb8" => PixelFormat::Rgb8,
        "bgr8" => PixelFormat::Bgr8,
        "mono8" | "8UC1" => PixelFormat::Gray8,
        "rgba8" => PixelFormat::Rgba8,
        "bgra8" => PixelFormat::Bgra8,
        other => return Err(ImageConvertError::UnsupportedEncoding(other.to_owned())),
    })
}

/// Converts scans, reusing buffers for scans that must be reordered.
#[derive(Debug, Default)]
pub struct ScanConverter {
    ranges: Vec<f32>,
    intensities: Vec<f32>,
}

impl ScanConverter {
    /// A converter with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// The controller view of `msg`: CCW angles, beam `i` at `angle_min + i * increment`,
    /// ranges as given (rplidar_ros writes `+inf` for no return; the controller treats 0, NaN,
    /// ±inf and out-of-`[range_min, range_max]` values as no return). A scan with a negative
    /// increment (a clockwise driver) is reversed so the increment becomes positive.
    pub fn view<'a>(&'a mut self, msg: &'a LaserScan) -> Result<ScanView<'a>, ScanConvertError> {
        let (min, inc) = (msg.angle_min, msg.angle_increment);
        if !min.is_finite() || !inc.is_finite() || inc == 0.0 {
            return Err(ScanConvertError::BadAngles {
                angle_min: min,
                angle_increment: inc,
            });
        }
        let n = msg.ranges.len();
        if n == 0 {
            return Err(ScanConvertError::Empty);
        }
        if !msg.intensities.is_empty() && msg.intensities.len() != n {
            return Err(ScanConvertError::IntensitiesLength {
                ranges: n,
                intensities: msg.intensities.len(),
            });
        }
        let stamp_us = msg.header.stamp.as_micros();
        if inc > 0.0 {
            return Ok(ScanView {
                stamp_us,
                angle_min_rad: min as f64,
                angle_increment_rad: inc as f64,
                range_min_m: msg.range_min,
                range_max_m: msg.range_max,
                ranges_m: &msg.ranges,
                intensities: (!msg.intensities.is_empty()).then_some(&msg.intensities[..]),
            });
        }
        self.ranges.clear();
        self.ranges.extend(msg.ranges.iter().rev());
        self.intensities.clear();
        self.intensities.extend(msg.intensities.iter().rev());
        Ok(ScanView {
            stamp_us,
            angle_min_rad: min as f64 + inc as f64 * (n - 1) as f64,
            angle_increment_rad: -(inc as f64),
            range_min_m: msg.range_min,
            range_max_m: msg.range_max,
            ranges_m: &self.ranges,
            intensities: (!self.intensities.is_empty()).then_some(&self.intensities[..]),
        })
    }
}

/// The controller frame of a raw image (no copy).
pub fn frame_view(msg: &Image) -> Result<FrameView<'_>, ImageConvertError> {
    let frame = FrameView {
        stamp_us: msg.header.stamp.as_micros(),
        width: msg.width,
        height: msg.height,
        stride_bytes: msg.step as usize,
        format: pixel_format(&msg.encoding)?,
        data: &msg.data,
    };
    frame.validate()?;
    Ok(frame)
}

/// Largest compressed image dimension accepted (guards against decompression bombs).
pub const MAX_DECODED_SIDE_PX: u32 = 8192;
/// Largest decoder allocation accepted.
pub const MAX_DECODE_ALLOC_BYTES: u64 = 256 * 1024 * 1024;

/// Decodes `sensor_msgs/CompressedImage` (JPEG or PNG, as image_transport's `compressed`
/// plugin sends them) into RGB8 or mono8 pixels owned by the decoder.
#[derive(Debug, Default)]
pub struct CompressedDecoder {
    pixels: Vec<u8>,
    width: u32,
    height: u32,
    format: Option<PixelFormat>,
    stamp_us: i64,
}

impl CompressedDecoder {
    /// A decoder with an empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Decodes `msg`; the frame borrows the decoder's buffer until the next call.
    pub fn decode(&mut self, msg: &CompressedImage) -> Result<FrameView<'_>, ImageConvertError> {
        let fmt = compressed_format(&msg.format, &msg.data)?;
        let name = if fmt == image::ImageFormat::Png {
            "png"
        } else {
            "jpeg"
        };
        let err = |e: image::ImageError| ImageConvertError::Decode {
            format: name,
            message: e.to_string(),
        };
        let mut reader = image::ImageReader::with_format(Cursor::new(&msg.data[..]), fmt);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_DECODED_SIDE_PX);
        limits.max_image_height = Some(MAX_DECODED_SIDE_PX);
        limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
        reader.limits(limits);
        let img = reader.decode().map_err(err)?;
        self.width = img.width();
        self.height = img.height();
        self.stamp_us = msg.header.stamp.as_micros();
        self.pixels.clear();
        let format = match img {
            image::DynamicImage::ImageLuma8(g) => {
                self.pixels.extend_from_slice(g.as_raw());
                PixelFormat::Gray8
            }
            image::DynamicImage::ImageRgb8(rgb) => {
                self.pixels.extend_from_slice(rgb.as_raw());
                PixelFormat::Rgb8
            }
            other => {
                self.pixels.extend_from_slice(other.to_rgb8().as_raw());
                PixelFormat::Rgb8
            }
        };
        self.format = Some(format);
        let frame = FrameView {
            stamp_us: self.stamp_us,
            width: self.width,
            height: self.height,
            stride_bytes: self.width as usize * format.bytes_per_pixel(),
            format,
            data: &self.pixels,
        };
        frame.validate()?;
        Ok(frame)
    }

    /// The last decoded frame, if any.
    pub fn last(&self) -> Option<FrameView<'_>> {
        let format = self.format?;
        Some(FrameView {
            stamp_us: self.stamp_us,
            width: self.width,
            height: self.height,
            stride_bytes: self.width as usize * format.bytes_per_pixel(),
            format,
            data: &self.pixels,
        })
    }
}

/// JPEG or PNG, from the `format` string (`"jpeg"`, `"png"`, `"bgr8; jpeg compressed bgr8"`)
/// or, when it names neither, from the payload's magic bytes.
fn compressed_format(format: &str, data: &[u8]) -> Result<image::ImageFormat, ImageConvertError> {
    let f = format.to_ascii_lowercase();
    if f.contains("png") {
        return Ok(image::ImageFormat::Png);
    }
    if f.contains("jpeg") || f.contains("jpg") {
        return Ok(image::ImageFormat::Jpeg);
    }
    match data {
        [0x89, b'P', b'N', b'G', ..] => Ok(image::ImageFormat::Png),
        [0xFF, 0xD8, ..] => Ok(image::ImageFormat::Jpeg),
        _ => Err(ImageConvertError::UnsupportedFormat(format.to_owned())),
    }
}

/// `geometry_msgs/Twist` of a planar command: `linear.x` (m/s forward), `angular.z` (rad/s CCW).
pub fn twist(linear_mps: f64, angular_radps: f64) -> Twist {
    Twist {
        linear: Vector3 {
            x: linear_mps,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: angular_radps,
        },
    }
}

/// One obstacle for RViz: centre in the robot frame and its danger radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleMarker {
    /// Centre x (m, forward).
    pub x_m: f64,
    /// Centre y (m, left).
    pub y_m: f64,
    /// Danger-circle radius (m).
    pub radius_m: f64,
}

/// Marker namespace of the obstacle cylinders.
pub const OBSTACLE_NS: &str = "agrinav_obstacles";
/// Height drawn for the obstacle cylinders (m).
pub const OBSTACLE_HEIGHT_M: f64 = 0.5;

/// A `MarkerArray` that replaces all previous obstacle markers: one DELETEALL, then one
/// CYLINDER per obstacle (diameter = twice the danger radius), in `header.frame_id`.
/// `out` is cleared and refilled so its allocations are reused between steps.
pub fn obstacle_markers(header: &Header, obstacles: &[ObstacleMarker], out: &mut MarkerArray) {
    out.markers.truncate(1);
    if out.markers.is_empty() {
        out.markers.push(Marker::default());
    }
    out.markers[0] = Marker {
        header: header.clone(),
        ns: OBSTACLE_NS.into(),
        action: Marker::DELETEALL as i32,
        ..Marker::default()
    };
    for (i, o) in obstacles.iter().enumerate() {
        out.markers.push(Marker {
            header: header.clone(),
            ns: OBSTACLE_NS.into(),
            id: i as i32,
            r#type: Marker::CYLINDER as i32,
            action: Marker::ADD as i32,
            pose: Pose {
                position: Point {
                    x: o.x_m,
                    y: o.y_m,
                    z: OBSTACLE_HEIGHT_M / 2.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
            scale: Vector3 {
                x: 2.0 * o.radius_m,
                y: 2.0 * o.radius_m,
                z: OBSTACLE_HEIGHT_M,
            },
            color: ColorRGBA {
                r: 0.9,
                g: 0.2,
                b: 0.1,
                a: 0.6,
            },
            lifetime: Duration { secs: 1, nsecs: 0 },
            ..Marker::default()
        });
    }
}

/// A mono8 `sensor_msgs/Image` of a binary mask (row-major, no padding; any non-zero pixel of
/// `mask` becomes 255, so the controller's 0/1 mask shows black/white in rqt_image_view),
/// written into `out` so the data buffer is reused.
pub fn mask_image(header: &Header, width: u32, height: u32, mask: &[u8], out: &mut Image) {
    out.header = header.clone();
    out.width = width;
    out.height = height;
    out.encoding.clear();
    out.encoding.push_str("mono8");
    out.is_bigendian = 0;
    out.step = width;
    out.data.clear();
    out.data
        .extend(mask.iter().map(|&m| if m != 0 { 255 } else { 0 }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrinav_lcm_types::ros1::Time;

    fn scan(inc: f32) -> LaserScan {
        LaserScan {
            header: Header {
                stamp: Time {
                    secs: 2,
                    nsecs: 500_000,
                },
                ..Header::default()
            },
            angle_min: -1.0,
            angle_increment: inc,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0, f32::INFINITY, 3.0],
            intensities: vec![5.0, 0.0, 7.0],
            ..LaserScan::default()
        }
    }

    #[test]
    fn ccw_scan_is_borrowed_as_is() {
        let msg = scan(0.5);
        let mut c = ScanConverter::new();
        let v = c.view(&msg).unwrap();
        assert_eq!(v.stamp_us, 2_000_500);
        assert_eq!(v.angle_min_rad, -1.0);
        assert_eq!(v.ranges_m.as_ptr(), msg.ranges.as_ptr());
        assert_eq!(v.intensities.unwrap(), &[5.0, 0.0, 7.0]);
        assert!(!v.is_valid_range(v.ranges_m[1]), "+inf is no return");
    }

    #[test]
    fn clockwise_scan_is_reversed_to_the_same_beam_angles() {
        let msg = scan(-0.5);
        let mut c = ScanConverter::new();
        let v = c.view(&msg).unwrap();
        // beams were at -1.0, -1.5, -2.0; now -2.0, -1.5, -1.0 with the ranges reversed
        assert_eq!(v.angle_min_rad, -2.0);
        assert_eq!(v.angle_increment_rad, 0.5);
        assert_eq!(v.ranges_m, &[3.0, f32::INFINITY, 1.0]);
        assert_eq!(v.intensities.unwrap(), &[7.0, 0.0, 5.0]);
    }

    #[test]
    fn bad_scans_are_typed_errors() {
        let mut c = ScanConverter::new();
        assert!(matches!(
            c.view(&scan(0.0)),
            Err(ScanConvertError::BadAngles { .. })
        ));
        assert!(matches!(
            c.view(&scan(f32::NAN)),
            Err(ScanConvertError::BadAngles { .. })
        ));
        let mut m = scan(0.5);
        m.intensities.pop();
        assert!(matches!(
            c.view(&m),
            Err(ScanConvertError::IntensitiesLength { .. })
        ));
        m.ranges.clear();
        assert_eq!(c.view(&m), Err(ScanConvertError::Empty));
    }

    #[test]
    fn raw_images_map_encodings_and_check_layout() {
        let mut img = Image {
            width: 2,
            height: 2,
            step: 8,
            encoding: "bgr8".into(),
            data: vec![0; 14],
            ..Image::default()
        };
        let f = frame_view(&img).unwrap();
        assert_eq!((f.format, f.stride_bytes), (PixelFormat::Bgr8, 8));
        img.data.pop();
        assert!(matches!(
            frame_view(&img),
            Err(ImageConvertError::Layout(FrameError::Truncated { .. }))
        ));
        img.encoding = "16UC1".into();
        assert!(matches!(
            frame_view(&img),
            Err(ImageConvertError::UnsupportedEncoding(_))
        ));
    }

    #[test]
    fn png_round_trip_and_garbage() {
        let mut png = Vec::new();
        let src = image::RgbImage::from_fn(4, 3, |x, y| image::Rgb([x as u8 * 10, y as u8, 7]));
        src.write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let msg = CompressedImage {
            format: "rgb8; png compressed rgb8".into(),
            data: png,
            ..CompressedImage::default()
        };
        let mut d = CompressedDecoder::new();
        let f = d.decode(&msg).unwrap();
        assert_eq!((f.width, f.height, f.format), (4, 3, PixelFormat::Rgb8));
        assert_eq!(f.data, src.as_raw().as_slice());
        let bad = CompressedImage {
            format: "jpeg".into(),
            data: vec![0xFF, 0xD8, 1, 2, 3],
            ..CompressedImage::default()
        };
        assert!(matches!(
            d.decode(&bad),
            Err(ImageConvertError::Decode { .. })
        ));
        let unknown = CompressedImage {
            format: "tiff".into(),
            data: vec![1, 2, 3],
            ..CompressedImage::default()
        };
        assert!(matches!(
            d.decode(&unknown),
            Err(ImageConvertError::UnsupportedFormat(_))
        ));
    }

    #[test]
    fn markers_replace_previous_set() {
        let mut out = MarkerArray::default();
        let h = Header {
            frame_id: "base_link".into(),
            ..Header::default()
        };
        let obs = [ObstacleMarker {
            x_m: 1.0,
            y_m: -0.5,
            radius_m: 0.2,
        }];
        obstacle_markers(&h, &obs, &mut out);
        obstacle_markers(&h, &obs, &mut out);
        assert_eq!(out.markers.len(), 2);
        assert_eq!(out.markers[0].action, Marker::DELETEALL as i32);
        assert_eq!(out.markers[1].r#type, Marker::CYLINDER as i32);
        assert!((out.markers[1].scale.x - 0.4).abs() < 1e-12);
    }
}
