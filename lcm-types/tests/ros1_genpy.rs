//! agrinav's ROS 1 wire types against ROS itself: Debian's genpy classes (md5sum, full definition
//! text, `serialize` bytes) via `/usr/bin/python3 tests/ros1_genpy.py`, and `rosmsg md5`.
//! Peers come from the Debian packages in scripts/apt-packages.txt; a missing peer fails the test.

use agrinav_lcm_types::ros1::{
    self, CameraInfo, ColorRGBA, CompressedImage, DecodeError, Duration, Header, Image, LaserScan,
    Marker, MarkerArray, Odometry, Point, Pose, PoseWithCovariance, Quaternion, RegionOfInterest,
    Ros1Message, Time, Twist, TwistWithCovariance, Vector3,
};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

struct Peer {
    types: BTreeMap<String, (String, String)>,
    samples: BTreeMap<String, Vec<u8>>,
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex from peer"))
        .collect()
}

fn peer() -> &'static Peer {
    static PEER: OnceLock<Peer> = OnceLock::new();
    PEER.get_or_init(|| {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros1_genpy.py");
        let out = Command::new("/usr/bin/python3")
            .arg(&script)
            .output()
            .expect("run /usr/bin/python3 (Debian python3 with python3-*-msgs installed)");
        assert!(
            out.status.success(),
            "genpy peer failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("peer JSON");
        let types = v["types"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, t)| {
                (
                    k.clone(),
                    (
                        t["md5"].as_str().unwrap().to_owned(),
                        t["full_text"].as_str().unwrap().to_owned(),
                    ),
                )
            })
            .collect();
        let samples = v["samples"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, h)| (k.clone(), unhex(h.as_str().unwrap())))
            .collect();
        Peer { types, samples }
    })
}

fn header(seq: u32, frame: &str) -> Header {
    Header {
        seq,
        stamp: Time {
            secs: 1_700_000_000,
            nsecs: 123_456_789,
        },
        frame_id: frame.into(),
    }
}

fn sample_marker() -> Marker {
    Marker {
        header: header(3, "base_link"),
        ns: "obstacles".into(),
        id: 42,
        r#type: Marker::CYLINDER as i32,
        action: Marker::ADD as i32,
        pose: Pose {
            position: Point {
                x: 1.25,
                y: -0.5,
                z: 0.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        scale: Vector3 {
            x: 0.4,
            y: 0.4,
            z: 0.5,
        },
        color: ColorRGBA {
            r: 1.0,
            g: 0.5,
            b: 0.0,
            a: 0.75,
        },
        lifetime: Duration {
            secs: -1,
            nsecs: 500,
        },
        frame_locked: true,
        points: vec![
            Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            Point {
                x: -1.0,
                y: -2.0,
                z: -3.0,
            },
        ],
        colors: vec![ColorRGBA {
            r: 0.0,
            g: 1.0,
            b: 0.0,
            a: 1.0,
        }],
        text: "Baum \u{fc}\u{df}".into(),
        mesh_resource: String::new(),
        mesh_use_embedded_materials: false,
    }
}

/// Decodes a body and encodes it again.
type RoundTrip = fn(&[u8]) -> Result<Vec<u8>, DecodeError>;

/// The same values as `samples()` in ros1_genpy.py, built with our types.
fn check_samples() -> Vec<(&'static str, Vec<u8>, RoundTrip)> {
    fn rt<M: Ros1Message>(b: &[u8]) -> Result<Vec<u8>, DecodeError> {
        Ok(M::from_bytes(b)?.to_bytes().unwrap())
    }
    let pi = std::f64::consts::PI;
    let scan = LaserScan {
        header: header(7, "laser"),
        angle_min: -pi as f32,
        angle_max: pi as f32,
        angle_increment: (2.0 * pi / 4.0) as f32,
        time_increment: 0.0001,
        scan_time: 0.1,
        range_min: 0.2,
        range_max: 30.0,
        ranges: vec![1.5, f32::INFINITY, 0.25, 12.0],
        intensities: vec![47.0, 0.0, 10.0, 3.5],
    };
    let image = Image {
        header: header(1, "camera"),
        height: 2,
        width: 3,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 9,
        data: (0..18).collect(),
    };
    let compressed = CompressedImage {
        header: header(2, "camera"),
        format: "jpeg".into(),
        data: vec![0xFF, 0xD8, 0xFF, 0xE0, 0, 16, 0xFF, 0xD9],
    };
    let info = CameraInfo {
        header: header(4, "camera"),
        height: 480,
        width: 640,
        distortion_model: "plumb_bob".into(),
        d: vec![-0.25, 0.125, 0.001, -0.002, 0.0],
        k: [600.0, 0.0, 320.0, 0.0, 601.5, 240.0, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            600.0, 0.0, 320.0, 0.0, 0.0, 601.5, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 1,
        binning_y: 2,
        roi: RegionOfInterest {
            x_offset: 10,
            y_offset: 20,
            height: 100,
            width: 200,
            do_rectify: true,
        },
    };
    let twist = Twist {
        linear: Vector3 {
            x: 0.5,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: -0.25,
        },
    };
    let mut pose_cov = [0.0; 36];
    let mut twist_cov = [0.0; 36];
    for i in 0..36 {
        pose_cov[i] = i as f64 * 0.5;
        twist_cov[i] = f64::from(-(i as i32)) * 0.25;
    }
    let odom = Odometry {
        header: header(9, "odom"),
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: 3.0,
                    y: 4.0,
                    z: 0.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.6,
                    w: 0.8,
                },
            },
            covariance: pose_cov,
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: 0.3,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.1,
                },
            },
            covariance: twist_cov,
        },
    };
    let markers = MarkerArray {
        markers: vec![sample_marker(), Marker::default()],
    };
    let status = ros1::std_msgs::String {
        data: r#"{"mode":"track"}"#.into(),
    };
    vec![
        (
            "sensor_msgs/LaserScan",
            scan.to_bytes().unwrap(),
            rt::<LaserScan>,
        ),
        ("sensor_msgs/Image", image.to_bytes().unwrap(), rt::<Image>),
        (
            "sensor_msgs/CompressedImage",
            compressed.to_bytes().unwrap(),
            rt::<CompressedImage>,
        ),
        (
            "sensor_msgs/CameraInfo",
            info.to_bytes().unwrap(),
            rt::<CameraInfo>,
        ),
        (
            "geometry_msgs/Twist",
            twist.to_bytes().unwrap(),
            rt::<Twist>,
        ),
        (
            "nav_msgs/Odometry",
            odom.to_bytes().unwrap(),
            rt::<Odometry>,
        ),
        (
            "visualization_msgs/MarkerArray",
            markers.to_bytes().unwrap(),
            rt::<MarkerArray>,
        ),
        (
            "visualization_msgs/Marker",
            sample_marker().to_bytes().unwrap(),
            rt::<Marker>,
        ),
        (
            "std_msgs/String",
            status.to_bytes().unwrap(),
            rt::<ros1::std_msgs::String>,
        ),
        (
            "std_msgs/Header",
            header(11, "map").to_bytes().unwrap(),
            rt::<Header>,
        ),
    ]
}

fn identity<M: Ros1Message>() -> (&'static str, &'static str, &'static str) {
    (M::ROS_TYPE, M::MD5SUM, M::DEFINITION)
}

fn all_types() -> Vec<(&'static str, &'static str, &'static str)> {
    use ros1::std_msgs::String as RosString;
    vec![
        identity::<Point>(),
        identity::<Pose>(),
        identity::<PoseWithCovariance>(),
        identity::<Quaternion>(),
        identity::<Twist>(),
        identity::<TwistWithCovariance>(),
        identity::<Vector3>(),
        identity::<Odometry>(),
        identity::<CameraInfo>(),
        identity::<CompressedImage>(),
        identity::<Image>(),
        identity::<LaserScan>(),
        identity::<RegionOfInterest>(),
        identity::<ColorRGBA>(),
        identity::<Header>(),
        identity::<RosString>(),
        identity::<Marker>(),
        identity::<MarkerArray>(),
    ]
}

#[test]
fn md5sums_and_definitions_equal_genpy() {
    let peer = peer();
    let ours = all_types();
    assert_eq!(
        ours.len(),
        peer.types.len(),
        "peer lists every vendored type"
    );
    for (name, md5, def) in ours {
        let (peer_md5, peer_text) = peer
            .types
            .get(name)
            .unwrap_or_else(|| panic!("{name} missing from peer"));
        assert_eq!(md5, peer_md5, "md5sum of {name}");
        assert_eq!(def, peer_text, "full definition of {name}");
    }
}

#[test]
fn md5sums_equal_rosmsg_md5() {
    for (name, md5) in [
        (LaserScan::ROS_TYPE, LaserScan::MD5SUM),
        (Image::ROS_TYPE, Image::MD5SUM),
        (CompressedImage::ROS_TYPE, CompressedImage::MD5SUM),
        (CameraInfo::ROS_TYPE, CameraInfo::MD5SUM),
        (Twist::ROS_TYPE, Twist::MD5SUM),
        (Odometry::ROS_TYPE, Odometry::MD5SUM),
        (MarkerArray::ROS_TYPE, MarkerArray::MD5SUM),
    ] {
        let out = Command::new("rosmsg")
            .args(["md5", name])
            .output()
            .expect("run rosmsg (Debian python3-rosmsg)");
        assert!(out.status.success(), "rosmsg md5 {name} failed");
        assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), md5, "{name}");
    }
}

#[test]
fn serialisation_equals_genpy_byte_for_byte() {
    let peer = peer();
    let samples = check_samples();
    assert_eq!(samples.len(), peer.samples.len());
    for (name, ours, roundtrip) in samples {
        let theirs = &peer.samples[name];
        assert_eq!(&ours, theirs, "encoding of the {name} sample");
        // and our decoder reads genpy's bytes back to the same bytes
        assert_eq!(&roundtrip(theirs).unwrap(), theirs, "decode/encode {name}");
    }
}

#[test]
fn every_truncation_of_every_sample_is_a_typed_error() {
    for (name, ours, roundtrip) in check_samples() {
        for cut in 0..ours.len() {
            match roundtrip(&ours[..cut]) {
                Err(DecodeError::Truncated { .. } | DecodeError::LengthTooLarge { .. }) => {}
                other => panic!("{name} cut at {cut}: {other:?}"),
            }
        }
        let mut longer = ours.clone();
        longer.push(0);
        assert!(
            matches!(
                roundtrip(&longer),
                Err(DecodeError::TrailingBytes { extra: 1, .. })
            ),
            "{name} with a trailing byte"
        );
    }
}

#[test]
fn huge_length_prefixes_are_rejected_before_allocating() {
    // A MarkerArray claiming 2^32-1 markers in 8 bytes, an Image whose data claims 4 GiB.
    let bogus = [0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0];
    assert!(matches!(
        MarkerArray::from_bytes(&bogus),
        Err(DecodeError::LengthTooLarge {
            count: u32::MAX,
            ..
        })
    ));
    let mut img = Image {
        encoding: "mono8".into(),
        data: vec![1, 2, 3],
        ..Image::default()
    }
    .to_bytes()
    .unwrap();
    let n = img.len();
    img[n - 7..n - 3].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        Image::from_bytes(&img),
        Err(DecodeError::LengthTooLarge { .. })
    ));
    // Every single-byte corruption of a marker array decodes or fails with a typed error, and
    // never reads past the input.
    let good = check_samples()
        .into_iter()
        .find(|s| s.0 == "visualization_msgs/MarkerArray")
        .unwrap()
        .1;
    for i in 0..good.len() {
        for v in [0x00, 0x7F, 0xFF] {
            let mut b = good.clone();
            b[i] = v;
            let _ = MarkerArray::from_bytes(&b);
        }
    }
}

#[test]
fn framed_bytes_carry_the_tcpros_length_prefix() {
    let t = Twist::default();
    let framed = t.to_framed_bytes().unwrap();
    assert_eq!(&framed[..4], &48u32.to_le_bytes());
    assert_eq!(Twist::from_framed_bytes(&framed).unwrap(), t);
    assert!(matches!(
        Twist::from_framed_bytes(&framed[..20]),
        Err(DecodeError::FrameLength { declared: 48, .. })
    ));
}

#[test]
fn committed_generated_code_is_up_to_date() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("ros1/gen_ros1.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg("--check")
        .output()
        .expect("run python3 ros1/gen_ros1.py --check");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
