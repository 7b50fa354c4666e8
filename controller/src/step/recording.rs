//! A flat binary recording of step inputs, so that one input sequence can be replayed through
//! the Rust API, the C ABI (`examples/c/agrinav_example.c`) and Python ctypes and the outputs
//! compared bit for bit. Encoding and decoding work on byte slices; reading files is the
//! caller's business.
//!
//! Layout (all little-endian): the 8-byte magic `AGRINAVR`, `u32` version (1), then one record
//! per step: `i64 time_us`, `u8 present` (bit 0 scan, bit 1 frame, bit 2 odometry), then if
//! present, in that order:
//! * scan: `i64 stamp_us, f64 angle_min_rad, f64 angle_increment_rad, f32 range_min_m,
//!   f32 range_max_m, u32 n, f32 ranges[n], u32 ni, f32 intensities[ni], u8 has_pose,
//!   f64 pose x_m, y_m, yaw_rad` (the pose is written, as zeros, even when `has_pose` is 0);
//! * frame: `i64 stamp_us, u32 width, u32 height, u32 stride_bytes, u32 pixel_format
//!   (PixelFormat as u32), u32 len, u8 data[len]`;
//! * odometry: `f64 v_mps, f64 yaw_rate_radps`.

use super::{Inputs, Odometry, ScanInput, SensorPose};
use crate::lidar::Scan;
use crate::vision::{FrameView, PixelFormat};

/// The file's first bytes.
pub const MAGIC: &[u8; 8] = b"AGRINAVR";
/// The layout version this module writes and reads.
pub const VERSION: u32 = 1;

/// Why a recording cannot be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordingError {
    /// The magic or version is wrong.
    #[error("not an agrinav step recording (bad magic or version {0})")]
    BadHeader(u32),
    /// The data ended inside a record.
    #[error("recording truncated in step {step} at byte {offset}")]
    Truncated {
        /// Index of the step being read.
        step: usize,
        /// Byte offset where data ran out.
        offset: usize,
    },
    /// A pixel format code is unknown.
    #[error("step {step}: unknown pixel format {code}")]
    PixelFormat {
        /// Index of the step being read.
        step: usize,
        /// The code found.
        code: u32,
    },
}

/// An owned camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFrame {
    /// Exposure time (µs).
    pub stamp_us: i64,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Row stride (bytes).
    pub stride_bytes: u32,
    /// Pixel layout.
    pub format: PixelFormat,
    /// Pixel bytes.
    pub data: Vec<u8>,
}

impl RecordedFrame {
    /// The borrowed frame.
    pub fn view(&self) -> FrameView<'_> {
        FrameView {
            stamp_us: self.stamp_us,
            width: self.width,
            height: self.height,
            stride_bytes: self.stride_bytes as usize,
            format: self.format,
            data: &self.data,
        }
    }
}

/// The inputs of one step, owned.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordedStep {
    /// Step time (µs).
    pub time_us: i64,
    /// New scan and, if known, the LiDAR's pose.
    pub scan: Option<(Scan, Option<SensorPose>)>,
    /// New frame.
    pub frame: Option<RecordedFrame>,
    /// Odometry.
    pub odometry: Option<Odometry>,
}

impl RecordedStep {
    /// Borrowed step inputs.
    pub fn inputs(&self) -> Inputs<'_> {
        Inputs {
            time_us: self.time_us,
            scan: self.scan.as_ref().map(|(s, pose)| ScanInput {
                scan: s.view(),
                sensor_pose: *pose,
            }),
            frame: self.frame.as_ref().map(RecordedFrame::view),
            odometry: self.odometry,
        }
    }
}

/// Pixel format from its C ABI / recording code.
pub fn pixel_format_from_code(code: u32) -> Option<PixelFormat> {
    Some(match code {
        0 => PixelFormat::Gray8,
        1 => PixelFormat::Rgb8,
        2 => PixelFormat::Bgr8,
        3 => PixelFormat::Rgba8,
        4 => PixelFormat::Bgra8,
        _ => return None,
    })
}

/// Encodes a step sequence.
pub fn encode(steps: &[RecordedStep]) -> Vec<u8> {
    let mut b = Vec::new();
    encode_header_into(&mut b);
    for st in steps {
        encode_step_into(&st.inputs(), &mut b);
    }
    b
}

/// Appends the magic and version that open every recording.
pub fn encode_header_into(b: &mut Vec<u8>) {
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
}

/// Appends one step record for `inputs` (borrowed, as a caller of `Controller::step` holds
/// them), so recording a live run needs no owned copy of its scans and frames.
pub fn encode_step_into(inputs: &Inputs<'_>, b: &mut Vec<u8>) {
    b.extend_from_slice(&inputs.time_us.to_le_bytes());
    let present = inputs.scan.is_some() as u8
        | (inputs.frame.is_some() as u8) << 1
        | (inputs.odometry.is_some() as u8) << 2;
    b.push(present);
    if let Some(si) = &inputs.scan {
        let s = &si.scan;
        b.extend_from_slice(&s.stamp_us.to_le_bytes());
        b.extend_from_slice(&s.angle_min_rad.to_le_bytes());
        b.extend_from_slice(&s.angle_increment_rad.to_le_bytes());
        b.extend_from_slice(&s.range_min_m.to_le_bytes());
        b.extend_from_slice(&s.range_max_m.to_le_bytes());
        for list in [s.ranges_m, s.intensities.unwrap_or(&[])] {
            b.extend_from_slice(&(list.len() as u32).to_le_bytes());
            for r in list.iter() {
                b.extend_from_slice(&r.to_le_bytes());
            }
        }
        b.push(si.sensor_pose.is_some() as u8);
        let p = si.sensor_pose.unwrap_or_default();
        for v in [p.x_m, p.y_m, p.yaw_rad] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    if let Some(f) = &inputs.frame {
        b.extend_from_slice(&f.stamp_us.to_le_bytes());
        for v in [f.width, f.height, f.stride_bytes as u32, f.format as u32] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&(f.data.len() as u32).to_le_bytes());
        b.extend_from_slice(f.data);
    }
    if let Some(o) = &inputs.odometry {
        b.extend_from_slice(&o.v_mps.to_le_bytes());
        b.extend_from_slice(&o.yaw_rate_radps.to_le_bytes());
    }
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    step: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], RecordingError> {
        let bytes = self
            .data
            .get(self.pos..self.pos + N)
            .ok_or(RecordingError::Truncated {
                step: self.step,
                offset: self.pos,
            })?;
        self.pos += N;
        let mut a = [0u8; N];
        a.copy_from_slice(bytes);
        Ok(a)
    }
    fn u32(&mut self) -> Result<u32, RecordingError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn i64(&mut self) -> Result<i64, RecordingError> {
        Ok(i64::from_le_bytes(self.take()?))
    }
    fn f64(&mut self) -> Result<f64, RecordingError> {
        Ok(f64::from_le_bytes(self.take()?))
    }
    fn f32(&mut self) -> Result<f32, RecordingError> {
        Ok(f32::from_le_bytes(self.take()?))
    }
    fn f32s(&mut self) -> Result<Vec<f32>, RecordingError> {
        let n = self.u32()? as usize;
        if self.data.len().saturating_sub(self.pos) / 4 < n {
            return Err(RecordingError::Truncated {
                step: self.step,
                offset: self.pos,
            });
        }
        (0..n).map(|_| self.f32()).collect()
    }
}

/// Decodes a step sequence written by [`encode`].
pub fn decode(data: &[u8]) -> Result<Vec<RecordedStep>, RecordingError> {
    if data.len() < 12 || &data[..8] != MAGIC {
        return Err(RecordingError::BadHeader(0));
    }
    let version = u32::from_le_bytes([data[8], data[9], data[10], data[11]]);
    if version != VERSION {
        return Err(RecordingError::BadHeader(version));
    }
    let mut r = Reader {
        data,
        pos: 12,
        step: 0,
    };
    let mut steps = Vec::new();
    while r.pos < data.len() {
        let time_us = r.i64()?;
        let [present] = r.take::<1>()?;
        let mut st = RecordedStep {
            time_us,
            ..RecordedStep::default()
        };
        if present & 1 != 0 {
            let stamp_us = r.i64()?;
            let angle_min_rad = r.f64()?;
            let angle_increment_rad = r.f64()?;
            let range_min_m = r.f32()?;
            let range_max_m = r.f32()?;
            let ranges_m = r.f32s()?;
            let intensities = r.f32s()?;
            let [has_pose] = r.take::<1>()?;
            let pose = SensorPose {
                x_m: r.f64()?,
                y_m: r.f64()?,
                yaw_rad: r.f64()?,
            };
            let pose = (has_pose != 0).then_some(pose);
            st.scan = Some((
                Scan {
                    stamp_us,
                    angle_min_rad,
                    angle_increment_rad,
                    range_min_m,
                    range_max_m,
                    ranges_m,
                    intensities,
                },
                pose,
            ));
        }
        if present & 2 != 0 {
            let stamp_us = r.i64()?;
            let width = r.u32()?;
            let height = r.u32()?;
            let stride_bytes = r.u32()?;
            let code = r.u32()?;
            let format = pixel_format_from_code(code)
                .ok_or(RecordingError::PixelFormat { step: r.step, code })?;
            let len = r.u32()? as usize;
            let bytes =
                data.get(r.pos..r.pos.saturating_add(len))
                    .ok_or(RecordingError::Truncated {
                        step: r.step,
                        offset: r.pos,
                    })?;
            r.pos += len;
            st.frame = Some(RecordedFrame {
                stamp_us,
                width,
                height,
                stride_bytes,
                format,
                data: bytes.to_vec(),
            });
        }
        if present & 4 != 0 {
            st.odometry = Some(Odometry {
                v_mps: r.f64()?,
                yaw_rate_radps: r.f64()?,
            });
        }
        steps.push(st);
        r.step += 1;
    }
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation_are_detected() {
        let steps = vec![
            RecordedStep {
                time_us: 0,
                scan: Some((
                    Scan {
                        stamp_us: -5,
                        angle_min_rad: -3.0,
                        angle_increment_rad: 0.01,
                        range_min_m: 0.15,
                        range_max_m: 30.0,
                        ranges_m: vec![1.0, f32::INFINITY, 0.0],
                        intensities: vec![],
                    },
                    Some(SensorPose {
                        x_m: 0.1,
                        y_m: 0.0,
                        yaw_rad: 3.1,
                    }),
                )),
                frame: None,
                odometry: Some(Odometry {
                    v_mps: 0.2,
                    yaw_rate_radps: -0.1,
                }),
            },
            RecordedStep {
                time_us: 100_000,
                scan: None,
                frame: Some(RecordedFrame {
                    stamp_us: 99_000,
                    width: 2,
                    height: 1,
                    stride_bytes: 6,
                    format: PixelFormat::Rgb8,
                    data: vec![1, 2, 3, 4, 5, 6],
                }),
                odometry: None,
            },
        ];
        let bytes = encode(&steps);
        assert_eq!(decode(&bytes).unwrap(), steps);
        assert_eq!(
            decode(&bytes[..bytes.len() - 1]).unwrap_err(),
            RecordingError::Truncated {
                step: 1,
                offset: bytes.len() - 6
            }
        );
        assert_eq!(decode(b"nope").unwrap_err(), RecordingError::BadHeader(0));
    }
}
