//! Field mapping between ROS 1 and LCM messages, for running the controller on either bus.
//!
//! | ROS 1 | LCM | mapping |
//! |---|---|---|
//! | `LaserScan.header.stamp` | `planar_lidar_t.utime` | µs since the epoch (ns truncated) |
//! | `angle_min`, `angle_increment` | `rad0`, `radstep` | same value (rad, CCW) |
//! | `ranges[i]` = `+inf`/NaN/outside `[range_min, range_max]` (no return) | `ranges[i]` = `0` | libbot marks no return with 0; back to ROS, `<= 0` or non-finite becomes `+inf` |
//! | `intensities` | `intensities` | copied (either may be empty) |
//! | `header.frame_id`, `range_min`, `range_max`, `angle_max` | — | LCM has none: set from [`LcmScanDefaults`]; `angle_max = rad0 + (n-1)·radstep` |
//! | `Image.header.stamp` | `image_t.utime` | µs |
//! | `width`, `height`, `step` | `width`, `height`, `row_stride` | same |
//! | `encoding` rgb8/bgr8/mono8/rgba8/bgra8 | `pixelformat` RGB/BGR/GRAY/RGBA/BGRA | FourCC constants of bot_core |
//! | `CompressedImage` `format` jpeg | `image_t` `pixelformat` MJPEG, `row_stride` 0 | JPEG bytes unchanged |
//! | `CompressedImage` `format` png | `image_t` RGB/GRAY raw | bot_core has no PNG code: decoded |
//! | `geometry_msgs/Twist` `linear.x`, `angular.z` | `drive_command_t.v_mps`, `omega_radps` | agrinav's LCM command to ROS |

use super::convert::{CompressedDecoder, ImageConvertError};
use agrinav_controller::vision::frame::PixelFormat;
use agrinav_lcm_types::lcm::agrinav::drive_command_t;
use agrinav_lcm_types::lcm::bot_core::{image_t, planar_lidar_t};
use agrinav_lcm_types::ros1::{CompressedImage, Header, Image, LaserScan, Time, Twist};
use thiserror::Error;

/// Why a message cannot be translated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapError {
    /// An array is longer than an LCM `int32` length allows, or a length is negative.
    #[error("{field} has {len} elements, outside LCM's int32 length range")]
    Length {
        /// The field.
        field: &'static str,
        /// Its length.
        len: i64,
    },
    /// The ROS image encoding has no bot_core pixel format.
    #[error("ROS encoding {0:?} has no bot_core pixel format")]
    Encoding(String),
    /// The bot_core pixel format has no ROS encoding agrinav maps.
    #[error("bot_core pixel format {0} has no ROS encoding here")]
    PixelFormat(i32),
    /// Compressed data could not be decoded (PNG, which bot_core cannot carry compressed).
    #[error(transparent)]
    Image(#[from] ImageConvertError),
    /// A raw image holds fewer bytes than `step * height`.
    #[error("image of {height} rows of {step} B needs {needed} B, has {len}")]
    ShortImage {
        /// Bytes per row.
        step: u32,
        /// Rows.
        height: u32,
        /// `step * height`.
        needed: u64,
        /// Data bytes.
        len: usize,
    },
    /// `size` disagrees with the data length.
    #[error("image_t size {size} but {len} data bytes")]
    Size {
        /// Declared size.
        size: i32,
        /// Data length.
        len: usize,
    },
}

fn len_i32(field: &'static str, len: usize) -> Result<i32, MapError> {
    i32::try_from(len).map_err(|_| MapError::Length {
        field,
        len: len as i64,
    })
}

/// Defaults for the ROS fields that `planar_lidar_t` does not carry.
#[derive(Debug, Clone, PartialEq)]
pub struct LcmScanDefaults {
    /// `header.frame_id`.
    pub frame_id: String,
    /// `range_min` (m).
    pub range_min_m: f32,
    /// `range_max` (m).
    pub range_max_m: f32,
}

impl Default for LcmScanDefaults {
    /// RPLIDAR S2: 0.05 m to 30 m, frame `laser` (rplidar_ros's default).
    fn default() -> Self {
        LcmScanDefaults {
            frame_id: "laser".into(),
            range_min_m: 0.05,
            range_max_m: 30.0,
        }
    }
}

/// `sensor_msgs/LaserScan` -> `bot_core.planar_lidar_t`.
pub fn scan_to_lcm(msg: &LaserScan) -> Result<planar_lidar_t, MapError> {
    let valid = |r: f32| r.is_finite() && r > 0.0 && r >= msg.range_min && r <= msg.range_max;
    Ok(planar_lidar_t {
        utime: msg.header.stamp.as_micros(),
        nranges: len_i32("ranges", msg.ranges.len())?,
        ranges: msg
            .ranges
            .iter()
            .map(|&r| if valid(r) { r } else { 0.0 })
            .collect(),
        nintensities: len_i32("intensities", msg.intensities.len())?,
        intensities: msg.intensities.clone(),
        rad0: msg.angle_min,
        radstep: msg.angle_increment,
    })
}

/// `bot_core.planar_lidar_t` -> `sensor_msgs/LaserScan`.
pub fn scan_from_lcm(msg: &planar_lidar_t, d: &LcmScanDefaults) -> LaserScan {
    let n = msg.ranges.len();
    LaserScan {
        header: Header {
            seq: 0,
            stamp: Time::from_micros(msg.utime),
            frame_id: d.frame_id.clone(),
        },
        angle_min: msg.rad0,
        angle_max: msg.rad0 + msg.radstep * n.saturating_sub(1) as f32,
        angle_increment: msg.radstep,
        time_increment: 0.0,
        scan_time: 0.0,
        range_min: d.range_min_m,
        range_max: d.range_max_m,
        ranges: msg
            .ranges
            .iter()
            .map(|&r| {
                if r.is_finite() && r > 0.0 {
                    r
                } else {
                    f32::INFINITY
                }
            })
            .collect(),
        intensities: msg.intensities.clone(),
    }
}

fn pixelformat(encoding: &str) -> Result<i32, MapError> {
    Ok(match encoding {
        "rgb8" => image_t::PIXEL_FORMAT_RGB,
        "bgr8" => image_t::PIXEL_FORMAT_BGR,
        "mono8" | "8UC1" => image_t::PIXEL_FORMAT_GRAY,
        "rgba8" => image_t::PIXEL_FORMAT_RGBA,
        "bgra8" => image_t::PIXEL_FORMAT_BGRA,
        other => return Err(MapError::Encoding(other.to_owned())),
    })
}

fn encoding(pixelformat: i32) -> Option<&'static str> {
    Some(match pixelformat {
        image_t::PIXEL_FORMAT_RGB => "rgb8",
        image_t::PIXEL_FORMAT_BGR => "bgr8",
        image_t::PIXEL_FORMAT_GRAY => "mono8",
        image_t::PIXEL_FORMAT_RGBA => "rgba8",
        image_t::PIXEL_FORMAT_BGRA => "bgra8",
        _ => return None,
    })
}

fn raw_image_t(
    utime: i64,
    w: u32,
    h: u32,
    stride: usize,
    fmt: i32,
    data: &[u8],
) -> Result<image_t, MapError> {
    Ok(image_t {
        utime,
        width: len_i32("width", w as usize)?,
        height: len_i32("height", h as usize)?,
        row_stride: len_i32("row_stride", stride)?,
        pixelformat: fmt,
        size: len_i32("data", data.len())?,
        data: data.to_vec(),
        nmetadata: 0,
        metadata: Vec::new(),
    })
}

/// `sensor_msgs/Image` -> `bot_core.image_t` (raw); an image with fewer bytes than
/// `step * height` (or none) is refused.
pub fn image_to_lcm(msg: &Image) -> Result<image_t, MapError> {
    let needed = u64::from(msg.step) * u64::from(msg.height);
    if msg.data.is_empty() || (msg.data.len() as u64) < needed {
        return Err(MapError::ShortImage {
            step: msg.step,
            height: msg.height,
            needed,
            len: msg.data.len(),
        });
    }
    raw_image_t(
        msg.header.stamp.as_micros(),
        msg.width,
        msg.height,
        msg.step as usize,
        pixelformat(&msg.encoding)?,
        &msg.data,
    )
}

/// `sensor_msgs/CompressedImage` -> `bot_core.image_t`: JPEG stays compressed (MJPEG), PNG is
/// decoded to raw RGB/GRAY with `decoder` (bot_core has no PNG code).
pub fn compressed_to_lcm(
    msg: &CompressedImage,
    decoder: &mut CompressedDecoder,
) -> Result<image_t, MapError> {
    let fmt = msg.format.to_ascii_lowercase();
    let is_jpeg =
        fmt.contains("jpeg") || fmt.contains("jpg") || msg.data.starts_with(&[0xFF, 0xD8]);
    if is_jpeg && !fmt.contains("png") {
        // Width and height are those of the decoded image; read them from the JPEG header.
        let frame = decoder.decode(msg)?;
        let (w, h) = (frame.width, frame.height);
        let mut out = raw_image_t(
            msg.header.stamp.as_micros(),
            w,
            h,
            0,
            image_t::PIXEL_FORMAT_MJPEG,
            &msg.data,
        )?;
        out.row_stride = 0;
        return Ok(out);
    }
    let frame = decoder.decode(msg)?;
    let code = match frame.format {
        PixelFormat::Gray8 => image_t::PIXEL_FORMAT_GRAY,
        _ => image_t::PIXEL_FORMAT_RGB,
    };
    raw_image_t(
        frame.stamp_us,
        frame.width,
        frame.height,
        frame.stride_bytes,
        code,
        frame.data,
    )
}

/// A ROS image from `bot_core.image_t`: either raw or (MJPEG) compressed.
#[derive(Debug, Clone, PartialEq)]
pub enum RosImage {
    /// A raw image.
    Raw(Image),
    /// A JPEG.
    Compressed(CompressedImage),
}

/// `bot_core.image_t` -> `sensor_msgs/Image` or `CompressedImage` (MJPEG).
pub fn image_from_lcm(msg: &image_t, frame_id: &str) -> Result<RosImage, MapError> {
    if msg.size < 0 || msg.size as usize != msg.data.len() {
        return Err(MapError::Size {
            size: msg.size,
            len: msg.data.len(),
        });
    }
    let header = Header {
        seq: 0,
        stamp: Time::from_micros(msg.utime),
        frame_id: frame_id.to_owned(),
    };
    if msg.pixelformat == image_t::PIXEL_FORMAT_MJPEG {
        return Ok(RosImage::Compressed(CompressedImage {
            header,
            format: "jpeg".into(),
            data: msg.data.clone(),
        }));
    }
    let enc = encoding(msg.pixelformat).ok_or(MapError::PixelFormat(msg.pixelformat))?;
    let dim = |field, v: i32| {
        u32::try_from(v).map_err(|_| MapError::Length {
            field,
            len: v as i64,
        })
    };
    Ok(RosImage::Raw(Image {
        header,
        height: dim("height", msg.height)?,
        width: dim("width", msg.width)?,
        encoding: enc.into(),
        is_bigendian: 0,
        step: dim("row_stride", msg.row_stride)?,
        data: msg.data.clone(),
    }))
}

/// agrinav's LCM drive command -> `geometry_msgs/Twist`.
pub fn command_to_twist(cmd: &drive_command_t) -> Twist {
    super::convert::twist(cmd.v_mps, cmd.omega_radps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrinav_lcm_types::lcm::LcmType;

    fn ros_scan() -> LaserScan {
        LaserScan {
            header: Header {
                seq: 3,
                stamp: Time {
                    secs: 1_700_000_000,
                    nsecs: 250_000_000,
                },
                frame_id: "laser".into(),
            },
            angle_min: -std::f32::consts::PI,
            angle_max: std::f32::consts::PI,
            angle_increment: std::f32::consts::PI / 2.0,
            range_min: 0.05,
            range_max: 30.0,
            ranges: vec![1.0, f32::INFINITY, f32::NAN, 0.01, 31.0],
            intensities: vec![1.0, 0.0, 0.0, 2.0, 3.0],
            ..LaserScan::default()
        }
    }

    #[test]
    fn scan_maps_stamp_angles_and_no_return_both_ways() {
        let ros = ros_scan();
        let lcm = scan_to_lcm(&ros).unwrap();
        assert_eq!(lcm.utime, 1_700_000_000_250_000);
        assert_eq!(
            (lcm.rad0, lcm.radstep),
            (ros.angle_min, ros.angle_increment)
        );
        assert_eq!(lcm.ranges, vec![1.0, 0.0, 0.0, 0.0, 0.0]);
        // survives the LCM wire (our codec, checked against lcm-gen by the LCM tests)
        let lcm = planar_lidar_t::decode(&lcm.encode().unwrap()).unwrap();
        let back = scan_from_lcm(&lcm, &LcmScanDefaults::default());
        assert_eq!(back.header.stamp, ros.header.stamp);
        assert_eq!(back.ranges[0], 1.0);
        assert!(back.ranges[1..].iter().all(|r| *r == f32::INFINITY));
        assert_eq!(back.intensities, ros.intensities);
        assert!((back.angle_max - (ros.angle_min + 4.0 * ros.angle_increment)).abs() < 1e-6);
    }

    #[test]
    fn raw_images_map_pixel_formats_both_ways() {
        let img = Image {
            header: Header {
                stamp: Time { secs: 5, nsecs: 0 },
                ..Header::default()
            },
            width: 2,
            height: 1,
            step: 6,
            encoding: "bgr8".into(),
            data: vec![1, 2, 3, 4, 5, 6],
            ..Image::default()
        };
        let l = image_to_lcm(&img).unwrap();
        assert_eq!(l.pixelformat, image_t::PIXEL_FORMAT_BGR);
        assert_eq!((l.row_stride, l.size, l.utime), (6, 6, 5_000_000));
        let RosImage::Raw(back) = image_from_lcm(&l, "").unwrap() else {
            panic!("raw expected")
        };
        assert_eq!(back, img);
        let mut bad = l.clone();
        bad.size = 7;
        assert!(matches!(
            image_from_lcm(&bad, ""),
            Err(MapError::Size { .. })
        ));
        bad = l;
        bad.pixelformat = image_t::PIXEL_FORMAT_UYVY;
        assert!(matches!(
            image_from_lcm(&bad, ""),
            Err(MapError::PixelFormat(_))
        ));
    }

    #[test]
    fn png_is_decoded_jpeg_stays_compressed() {
        let src = image::RgbImage::from_fn(3, 2, |x, y| image::Rgb([x as u8, y as u8, 9]));
        let mut png = Vec::new();
        src.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let mut dec = CompressedDecoder::new();
        let msg = CompressedImage {
            format: "png".into(),
            data: png,
            ..CompressedImage::default()
        };
        let l = compressed_to_lcm(&msg, &mut dec).unwrap();
        assert_eq!(l.pixelformat, image_t::PIXEL_FORMAT_RGB);
        assert_eq!(l.data, src.as_raw().clone());
        let mut jpg = Vec::new();
        src.write_to(
            &mut std::io::Cursor::new(&mut jpg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
        let msg = CompressedImage {
            format: "jpeg".into(),
            data: jpg.clone(),
            ..CompressedImage::default()
        };
        let l = compressed_to_lcm(&msg, &mut dec).unwrap();
        assert_eq!(
            (l.pixelformat, l.width, l.height),
            (image_t::PIXEL_FORMAT_MJPEG, 3, 2)
        );
        let RosImage::Compressed(c) = image_from_lcm(&l, "cam").unwrap() else {
            panic!("compressed expected")
        };
        assert_eq!(c.data, jpg);
    }

    #[test]
    fn lcm_command_becomes_twist() {
        let cmd = drive_command_t {
            v_mps: 0.4,
            omega_radps: -0.2,
            ..drive_command_t::default()
        };
        let t = command_to_twist(&cmd);
        assert_eq!((t.linear.x, t.angular.z, t.linear.y), (0.4, -0.2, 0.0));
    }
}
