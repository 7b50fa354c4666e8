//! A camera frame as the controller sees it: borrowed pixels with an explicit layout.

/// Pixel layouts the controller accepts. Compressed images are decoded by the adapters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum PixelFormat {
    /// 8-bit gray, 1 byte per pixel.
    Gray8 = 0,
    /// 8-bit R, G, B.
    Rgb8 = 1,
    /// 8-bit B, G, R (OpenCV's and many ROS drivers' order).
    Bgr8 = 2,
    /// 8-bit R, G, B, A (alpha ignored).
    Rgba8 = 3,
    /// 8-bit B, G, R, A (alpha ignored).
    Bgra8 = 4,
}

impl PixelFormat {
    /// Bytes per pixel.
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            PixelFormat::Gray8 => 1,
            PixelFormat::Rgb8 | PixelFormat::Bgr8 => 3,
            PixelFormat::Rgba8 | PixelFormat::Bgra8 => 4,
        }
    }
}

/// Why a frame cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Width or height is zero.
    #[error("frame is empty ({width}x{height})")]
    Empty {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// The stride is smaller than one row of pixels.
    #[error("stride {stride_bytes} B is smaller than a row of {row_bytes} B")]
    StrideTooSmall {
        /// Given stride.
        stride_bytes: usize,
        /// Bytes one row needs.
        row_bytes: usize,
    },
    /// The buffer is shorter than the layout needs.
    #[error("buffer has {got} B, layout {width}x{height} stride {stride_bytes} needs {need} B")]
    Truncated {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Stride in bytes.
        stride_bytes: usize,
        /// Bytes needed.
        need: usize,
        /// Bytes given.
        got: usize,
    },
}

/// A borrowed camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameView<'a> {
    /// Time the frame was exposed, µs since the caller's epoch.
    pub stamp_us: i64,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Bytes from the start of one row to the next (>= width * bytes per pixel).
    pub stride_bytes: usize,
    /// Pixel layout.
    pub format: PixelFormat,
    /// Pixel bytes, row-major, at least `stride_bytes * (height - 1) + width * bpp` long.
    pub data: &'a [u8],
}

impl<'a> FrameView<'a> {
    /// Checks the layout against the buffer, so that later stages may index without checks.
    pub fn validate(&self) -> Result<(), FrameError> {
        if self.width == 0 || self.height == 0 {
            return Err(FrameError::Empty {
                width: self.width,
                height: self.height,
            });
        }
        let row_bytes = self.width as usize * self.format.bytes_per_pixel();
        if self.stride_bytes < row_bytes {
            return Err(FrameError::StrideTooSmall {
                stride_bytes: self.stride_bytes,
                row_bytes,
            });
        }
        let need = self
            .stride_bytes
            .checked_mul(self.height as usize - 1)
            .and_then(|v| v.checked_add(row_bytes))
            .unwrap_or(usize::MAX);
        if self.data.len() < need {
            return Err(FrameError::Truncated {
                width: self.width,
                height: self.height,
                stride_bytes: self.stride_bytes,
                need,
                got: self.data.len(),
            });
        }
        Ok(())
    }
}
