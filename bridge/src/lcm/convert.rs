//! Conversions from bot_core LCM messages into the controller's input types: a
//! `planar_lidar_t` into a [`Scan`], an `image_t` (RGB, BGR, GRAY or MJPEG) into a [`FrameView`]
//! over a buffer the caller reuses. Each bad message gives a typed [`InputError`].

use agrinav_controller::lidar::Scan;
use agrinav_controller::vision::{FrameError, FrameView, PixelFormat};
use agrinav_lcm_types::lcm::bot_core::{image_t, planar_lidar_t};

/// Largest decoded MJPEG frame accepted (pixels per side).
pub const MAX_JPEG_SIDE_PX: u32 = 8192;

/// Why a scan or image message cannot become a controller input.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The scan has no beams.
    #[error("scan has no ranges")]
    EmptyScan,
    /// `rad0` or `radstep` is not finite, or `radstep` is 0.
    #[error("scan angles rad0={rad0}, radstep={radstep} are unusable")]
    ScanAngles {
        /// Angle of the first beam.
        rad0: f32,
        /// Angle between beams.
        radstep: f32,
    },
    /// Intensities are present but not one per range.
    #[error("scan has {ranges} ranges but {intensities} intensities")]
    IntensityCount {
        /// Ranges.
        ranges: usize,
        /// Intensities.
        intensities: usize,
    },
    /// A pixel format agrinav does not take.
    #[error("unsupported pixel format {0} (agrinav takes RGB, BGR, GRAY and MJPEG)")]
    PixelFormat(i32),
    /// Width, height or stride negative.
    #[error("image geometry {width}x{height} stride {row_stride} is invalid")]
    Geometry {
        /// Width.
        width: i32,
        /// Height.
        height: i32,
        /// Row stride.
        row_stride: i32,
    },
    /// The raw frame's layout does not fit its data.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The MJPEG frame does not decode.
    #[error("MJPEG frame does not decode: {0}")]
    Jpeg(String),
    /// The decoded JPEG has a colour type agrinav does not take.
    #[error("MJPEG frame decodes to unsupported colour type {0}")]
    JpegColor(String),
    /// The decoded JPEG's size disagrees with the message's width/height.
    #[error("MJPEG frame is {got_w}x{got_h}, message says {want_w}x{want_h}")]
    JpegSize {
        /// Decoded width.
        got_w: u32,
        /// Decoded height.
        got_h: u32,
        /// Message width.
        want_w: i32,
        /// Message height.
        want_h: i32,
    },
}

/// Converts a `planar_lidar_t` into a scan stamped `stamp_us` (the caller's clock). A negative
/// `radstep` (clockwise sensor) is turned into the controller's CCW order by reversing the beams.
/// Range limits: bot_core carries none, so the caller gives them.
pub fn scan_from_lcm(
    msg: &planar_lidar_t,
    stamp_us: i64,
    range_min_m: f32,
    range_max_m: f32,
    out: &mut Scan,
) -> Result<(), InputError> {
    let n = msg.ranges.len();
    if n == 0 {
        return Err(InputError::EmptyScan);
    }
    if !msg.rad0.is_finite() || !msg.radstep.is_finite() || msg.radstep == 0.0 {
        return Err(InputError::ScanAngles {
            rad0: msg.rad0,
            radstep: msg.radstep,
        });
    }
    if !msg.intensities.is_empty() && msg.intensities.len() != n {
        return Err(InputError::IntensityCount {
            ranges: n,
            intensities: msg.intensities.len(),
        });
    }
    out.stamp_us = stamp_us;
    out.range_min_m = range_min_m;
    out.range_max_m = range_max_m;
    out.ranges_m.clear();
    out.intensities.clear();
    let rad0 = f64::from(msg.rad0);
    let step = f64::from(msg.radstep);
    if step > 0.0 {
        out.angle_min_rad = rad0;
        out.angle_increment_rad = step;
        out.ranges_m.extend_from_slice(&msg.ranges);
        out.intensities.extend_from_slice(&msg.intensities);
    } else {
        out.angle_min_rad = rad0 + step * (n - 1) as f64;
        out.angle_increment_rad = -step;
        out.ranges_m.extend(msg.ranges.iter().rev());
        out.intensities.extend(msg.intensities.iter().rev());
    }
    Ok(())
}

/// Pixel storage for a converted image, reused from frame to frame (MJPEG decodes into it).
#[derive(Debug, Default)]
pub struct FrameBuf {
    pixels: Vec<u8>,
}

/// Converts an `image_t` into a frame stamped `stamp_us`. Raw formats borrow the message's
/// bytes; MJPEG is decoded (the `image` crate, JPEG only) into `buf`.
pub fn frame_from_lcm<'a>(
    msg: &'a image_t,
    stamp_us: i64,
    buf: &'a mut FrameBuf,
) -> Result<FrameView<'a>, InputError> {
    if msg.width <= 0 || msg.height <= 0 || msg.row_stride < 0 {
        return Err(InputError::Geometry {
            width: msg.width,
            height: msg.height,
            row_stride: msg.row_stride,
        });
    }
    let raw = |format: PixelFormat| -> Result<FrameView<'a>, InputError> {
        let f = FrameView {
            stamp_us,
            width: msg.width as u32,
            height: msg.height as u32,
            stride_bytes: msg.row_stride as usize,
            format,
            data: &msg.data,
        };
        f.validate()?;
        Ok(f)
    };
    match msg.pixelformat {
        image_t::PIXEL_FORMAT_RGB => raw(PixelFormat::Rgb8),
        image_t::PIXEL_FORMAT_BGR => raw(PixelFormat::Bgr8),
        image_t::PIXEL_FORMAT_GRAY => raw(PixelFormat::Gray8),
        image_t::PIXEL_FORMAT_MJPEG => decode_jpeg(msg, stamp_us, buf),
        other => Err(InputError::PixelFormat(other)),
    }
}

fn decode_jpeg<'a>(
    msg: &image_t,
    stamp_us: i64,
    buf: &'a mut FrameBuf,
) -> Result<FrameView<'a>, InputError> {
    use image::ImageDecoder;
    let jpeg = |e: image::ImageError| InputError::Jpeg(e.to_string());
    let mut dec =
        image::codecs::jpeg::JpegDecoder::new(std::io::Cursor::new(&msg.data[..])).map_err(jpeg)?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_JPEG_SIDE_PX);
    limits.max_image_height = Some(MAX_JPEG_SIDE_PX);
    dec.set_limits(limits).map_err(jpeg)?;
    let (w, h) = dec.dimensions();
    if i64::from(w) != i64::from(msg.width) || i64::from(h) != i64::from(msg.height) {
        return Err(InputError::JpegSize {
            got_w: w,
            got_h: h,
            want_w: msg.width,
            want_h: msg.height,
        });
    }
    let format = match dec.color_type() {
        image::ColorType::L8 => PixelFormat::Gray8,
        image::ColorType::Rgb8 => PixelFormat::Rgb8,
        other => return Err(InputError::JpegColor(format!("{other:?}"))),
    };
    let total =
        usize::try_from(dec.total_bytes()).map_err(|_| InputError::Jpeg("too large".into()))?;
    buf.pixels.resize(total, 0);
    dec.read_image(&mut buf.pixels).map_err(jpeg)?;
    let f = FrameView {
        stamp_us,
        width: w,
        height: h,
        stride_bytes: w as usize * format.bytes_per_pixel(),
        format,
        data: &buf.pixels,
    };
    f.validate()?;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan_msg(ranges: Vec<f32>, rad0: f32, radstep: f32) -> planar_lidar_t {
        planar_lidar_t {
            utime: 1,
            nranges: ranges.len() as i32,
            ranges,
            rad0,
            radstep,
            ..Default::default()
        }
    }

    #[test]
    fn scans_convert_in_ccw_order() {
        let mut s = Scan::default();
        scan_from_lcm(
            &scan_msg(vec![1.0, 2.0, 3.0], -0.5, 0.5),
            7,
            0.1,
            20.0,
            &mut s,
        )
        .unwrap();
        assert_eq!(
            (s.stamp_us, s.angle_min_rad, s.angle_increment_rad),
            (7, -0.5, 0.5)
        );
        assert_eq!(s.ranges_m, vec![1.0, 2.0, 3.0]);
        // Clockwise: reversed, same beam directions.
        scan_from_lcm(
            &scan_msg(vec![1.0, 2.0, 3.0], 0.5, -0.5),
            7,
            0.1,
            20.0,
            &mut s,
        )
        .unwrap();
        assert_eq!((s.angle_min_rad, s.angle_increment_rad), (-0.5, 0.5));
        assert_eq!(s.ranges_m, vec![3.0, 2.0, 1.0]);
    }

    #[test]
    fn bad_scans_are_typed_errors() {
        let mut s = Scan::default();
        assert!(matches!(
            scan_from_lcm(&scan_msg(vec![], 0.0, 0.1), 0, 0.1, 20.0, &mut s),
            Err(InputError::EmptyScan)
        ));
        assert!(matches!(
            scan_from_lcm(&scan_msg(vec![1.0], f32::NAN, 0.1), 0, 0.1, 20.0, &mut s),
            Err(InputError::ScanAngles { .. })
        ));
        let mut m = scan_msg(vec![1.0, 2.0], 0.0, 0.1);
        m.nintensities = 1;
        m.intensities = vec![5.0];
        assert!(matches!(
            scan_from_lcm(&m, 0, 0.1, 20.0, &mut s),
            Err(InputError::IntensityCount {
                ranges: 2,
                intensities: 1
            })
        ));
    }

    fn image_msg(format: i32, w: i32, h: i32, stride: i32, data: Vec<u8>) -> image_t {
        image_t {
            width: w,
            height: h,
            row_stride: stride,
            pixelformat: format,
            size: data.len() as i32,
            data,
            ..Default::default()
        }
    }

    #[test]
    fn raw_formats_borrow_and_validate() {
        let mut buf = FrameBuf::default();
        let m = image_msg(image_t::PIXEL_FORMAT_BGR, 2, 2, 8, vec![0; 14]);
        let f = frame_from_lcm(&m, 3, &mut buf).unwrap();
        assert_eq!(
            (f.format, f.stride_bytes, f.width),
            (PixelFormat::Bgr8, 8, 2)
        );
        let m = image_msg(image_t::PIXEL_FORMAT_GRAY, 4, 2, 4, vec![0; 7]);
        assert!(matches!(
            frame_from_lcm(&m, 3, &mut buf),
            Err(InputError::Frame(FrameError::Truncated { .. }))
        ));
        let m = image_msg(image_t::PIXEL_FORMAT_YUYV, 2, 2, 4, vec![0; 8]);
        assert!(matches!(
            frame_from_lcm(&m, 3, &mut buf),
            Err(InputError::PixelFormat(_))
        ));
        let m = image_msg(image_t::PIXEL_FORMAT_RGB, -1, 2, 4, vec![]);
        assert!(matches!(
            frame_from_lcm(&m, 3, &mut buf),
            Err(InputError::Geometry { .. })
        ));
    }

    #[test]
    fn mjpeg_decodes_and_garbage_is_an_error() {
        // A 16x8 RGB JPEG made with the image crate's encoder: left half red, right half blue.
        let mut rgb = Vec::new();
        for _y in 0..8 {
            for x in 0..16 {
                rgb.extend_from_slice(if x < 8 { &[255, 0, 0] } else { &[0, 0, 255] });
            }
        }
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode(&rgb, 16, 8, image::ExtendedColorType::Rgb8)
            .unwrap();
        let mut buf = FrameBuf::default();
        let m = image_msg(image_t::PIXEL_FORMAT_MJPEG, 16, 8, 0, jpeg.clone());
        let f = frame_from_lcm(&m, 3, &mut buf).unwrap();
        assert_eq!(
            (f.width, f.height, f.format, f.data.len()),
            (16, 8, PixelFormat::Rgb8, 16 * 8 * 3)
        );
        assert!(
            f.data[0] > 200 && f.data[2] < 60,
            "left pixel {:?}",
            &f.data[..3]
        );
        let right = (8 * 16 - 1) * 3;
        assert!(
            f.data[right + 2] > 200 && f.data[right] < 60,
            "right pixel {:?}",
            &f.data[right..right + 3]
        );
        let m = image_msg(image_t::PIXEL_FORMAT_MJPEG, 8, 8, 0, jpeg);
        assert!(matches!(
            frame_from_lcm(&m, 3, &mut buf),
            Err(InputError::JpegSize { .. })
        ));
        let m = image_msg(
            image_t::PIXEL_FORMAT_MJPEG,
            16,
            8,
            0,
            vec![0xff, 0xd8, 0xff, 0, 1, 2],
        );
        assert!(matches!(
            frame_from_lcm(&m, 3, &mut buf),
            Err(InputError::Jpeg(_))
        ));
    }
}
