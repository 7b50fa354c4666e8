//! The SDK's "HQ node": one measurement in the integer units every scan format is converted to
//! (`sl_lidar_response_measurement_node_hq_t`), and the standard 5-byte node (answer 0x81,
//! algorithms.md §1.4).
//!
//! Keeping the SDK's integers (not floats) is what lets a scan assembled here equal, bit for bit,
//! the one rplidar_ros publishes from the same bytes.

/// Bit 0 of [`Node::flag`]: this node starts a new rotation.
pub const FLAG_SYNC: u8 = 0x1;

/// One measurement, raw RPLIDAR convention (angle clockwise seen from above).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Node {
    /// Angle in degrees × 16384 / 90 (q14 of a quarter turn).
    pub angle_z_q14: u16,
    /// Distance in mm × 4; 0 means no return.
    pub dist_mm_q2: u32,
    /// Quality, 0..255 (rplidar_ros publishes `quality >> 2` as intensity).
    pub quality: u8,
    /// Bit 0: sync (new rotation); bit 1: its complement, as the SDK fills it.
    pub flag: u8,
}

impl Node {
    /// True when this node starts a rotation.
    pub fn is_sync(&self) -> bool {
        self.flag & FLAG_SYNC != 0
    }

    /// Angle in degrees as the SDK computes it: `q14 * 90.f / 16384.f` in `f32`.
    pub fn angle_deg(&self) -> f32 {
        f32::from(self.angle_z_q14) * 90.0 / 16384.0
    }

    /// Sets the angle as the SDK's `setAngle` does: `(u32)(deg * 16384.f / 90.f)`, stored in the
    /// 16-bit field (so exactly 360° wraps to 0, as in the SDK).
    pub fn set_angle_deg(&mut self, deg: f32) {
        self.angle_z_q14 = (deg * 16384.0 / 90.0) as u32 as u16;
    }

    /// Builds a node from a q6 angle (degrees × 64, 0 ≤ q6 < 360·64), as every capsule handler
    /// does: `angle_z_q14 = (q6 << 8) / 90`.
    pub fn from_q6(angle_q6: u32, dist_mm_q2: u32, quality: u8, sync: bool) -> Node {
        Node {
            angle_z_q14: ((angle_q6 << 8) / 90) as u16,
            dist_mm_q2,
            quality,
            flag: if sync { FLAG_SYNC } else { 0x2 },
        }
    }
}

/// Size of a standard measurement node.
pub const STANDARD_NODE_LEN: usize = 5;

/// Byte 0 check of a standard node: the start bit and its complement must differ.
pub fn standard_byte0_ok(b0: u8) -> bool {
    ((b0 >> 1) ^ b0) & 1 == 1
}

/// Byte 1 check of a standard node: the check bit C is always 1.
pub fn standard_byte1_ok(b1: u8) -> bool {
    b1 & 1 == 1
}

/// Decodes a standard 5-byte node (checks already passed) into an HQ node the way the SDK's
/// `handler_normalnode` converts it. The q6 angle is not range-checked by the SDK either: a value
/// above 360° passes through (the scan builder clamps nothing; rplidar_ros bins by angle).
pub fn decode_standard(b: &[u8; STANDARD_NODE_LEN]) -> Node {
    let angle_q6 = u32::from(u16::from_le_bytes([b[1], b[2]]) >> 1);
    Node {
        angle_z_q14: ((angle_q6 << 8) / 90) as u16,
        dist_mm_q2: u32::from(u16::from_le_bytes([b[3], b[4]])),
        quality: (b[0] >> 2) << 2,
        flag: b[0] & FLAG_SYNC,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_node_decodes_by_the_table() {
        // S = 1, quality 15, angle 90.5° (q6 = 5792), distance 1234.25 mm (q2 = 4937).
        let q6: u16 = 5792;
        let a = (q6 << 1) | 1;
        let d: u16 = 4937;
        let b = [
            (15 << 2) | 0b01,
            a as u8,
            (a >> 8) as u8,
            d as u8,
            (d >> 8) as u8,
        ];
        assert!(standard_byte0_ok(b[0]) && standard_byte1_ok(b[1]));
        let n = decode_standard(&b);
        assert!(n.is_sync());
        assert_eq!(n.quality, 60);
        assert_eq!(n.dist_mm_q2, 4937);
        // 90.5° in q14: 5792 * 256 / 90 = 16475 (integer division).
        assert_eq!(n.angle_z_q14, 16475);
        assert!((n.angle_deg() - 90.5).abs() < 0.01);
    }

    #[test]
    fn byte_checks_reject_bad_flags() {
        assert!(!standard_byte0_ok(0b00)); // S = !S = 0
        assert!(!standard_byte0_ok(0b11)); // S = !S = 1
        assert!(standard_byte0_ok(0b10));
        assert!(!standard_byte1_ok(0x10));
    }

    #[test]
    fn set_angle_wraps_like_the_sdk() {
        let mut n = Node::default();
        n.set_angle_deg(360.0);
        assert_eq!(n.angle_z_q14, 0);
        n.set_angle_deg(180.0);
        assert_eq!(n.angle_z_q14, 32768);
    }
}
