//! The sensor ports both FMUs declare — the plant FMU as outputs, the controller FMU as inputs —
//! in one place, so the names a master wires by (`plant.* -> controller.*`) cannot drift apart:
//! `scan.valid`, `scan.range[i]` (FMI 3: one `Float64` array `scan.range`), `scan.angle_min`,
//! `scan.angle_increment`, `odometry.valid`, `odometry.v`, `odometry.yaw_rate`, the camera frame
//! the ASAM OSMP way (`camera.base.lo`, `camera.base.hi`, `camera.size`; FMI 3: a `Binary`
//! `camera.frame`) and `camera.width`, `camera.height`, `camera.stride`, `camera.format`.

use super::ports::{FmiVersion, PortError, PortList, PortSpec, Slot, Start};

/// Which side of the connection declares the ports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The consumer (the controller FMU).
    Input,
    /// The producer (the plant FMU).
    Output,
}

/// Where the sensor ports landed in the value stores.
#[derive(Debug, Clone, Copy)]
pub struct SensorPorts {
    /// `scan.valid`: a new scan this step.
    pub scan_valid: Slot,
    /// The ranges (N consecutive Reals; FMI 3 one array).
    pub ranges: Slot,
    /// `scan.angle_min`.
    pub angle_min: Slot,
    /// `scan.angle_increment`.
    pub angle_inc: Slot,
    /// `odometry.valid`.
    pub odo_valid: Slot,
    /// `odometry.v`.
    pub odo_v: Slot,
    /// `odometry.yaw_rate`.
    pub odo_w: Slot,
    /// FMI 2: `camera.base.lo`, `camera.base.hi`, `camera.size`.
    pub osmp: Option<[Slot; 3]>,
    /// FMI 3: `camera.frame`.
    pub frame: Option<Slot>,
    /// `camera.width`, `camera.height`, `camera.stride`, `camera.format`.
    pub cam_dims: [Slot; 4],
}

/// Declares the sensor ports for `beams` beams on `side`, in the order above.
pub fn add_sensor_ports(
    l: &mut PortList,
    beams: usize,
    side: Side,
) -> Result<SensorPorts, PortError> {
    let fmi3 = l.version() == FmiVersion::Fmi3;
    let port = |name: String, start: Start, d: String| match side {
        Side::Input => PortSpec::input(name, start, d),
        Side::Output => PortSpec::output(name, start, d),
    };
    let mut add = |spec: PortSpec| -> Result<Slot, PortError> {
        let vr = l.add(spec)?;
        Ok(*l.slot(vr).expect("VR just added"))
    };
    let real = |x: f64| Start::Real(vec![x]);
    let int = |x: i32| Start::Integer(vec![x]);
    let p = |name: &str, start: Start, d: &str| port(name.into(), start, d.into());

    let scan_valid = add(p(
        "scan.valid",
        Start::Boolean(vec![false]),
        "A new scan this step",
    ))?;
    let n = beams;
    let ranges = if fmi3 {
        add(p(
            "scan.range",
            Start::Real(vec![0.0; n]),
            "Ranges, beam i at angle_min + i*angle_increment (0 or inf: no return)",
        )
        .unit("m")
        .array(n))?
    } else {
        let first = add(p(
            "scan.range[0]",
            real(0.0),
            "Range of beam 0 (0 or inf: no return)",
        )
        .unit("m"))?;
        for i in 1..n {
            add(port(
                format!("scan.range[{i}]"),
                real(0.0),
                format!("Range of beam {i}"),
            )
            .unit("m"))?;
        }
        Slot { len: n, ..first }
    };
    let angle_min = add(p(
        "scan.angle_min",
        real(-std::f64::consts::PI),
        "Angle of beam 0 (CCW, LiDAR frame)",
    )
    .unit("rad"))?;
    let angle_inc = add(p(
        "scan.angle_increment",
        real(std::f64::consts::TAU / n as f64),
        "Angle between beams",
    )
    .unit("rad"))?;
    let odo_valid = add(p(
        "odometry.valid",
        Start::Boolean(vec![false]),
        "Odometry is given this step",
    ))?;
    let odo_v = add(p("odometry.v", real(0.0), "Measured forward speed").unit("m/s"))?;
    let odo_w = add(p("odometry.yaw_rate", real(0.0), "Measured yaw rate (CCW)").unit("rad/s"))?;
    let (osmp, frame) = if fmi3 {
        let f = add(p(
            "camera.frame",
            Start::Binary(Vec::new()),
            "Frame pixels, row-major (empty: no frame this step)",
        )
        .mime("application/octet-stream"))?;
        (None, Some(f))
    } else {
        let lo = add(p(
            "camera.base.lo",
            int(0),
            "OSMP: low 32 bits of the frame's address",
        ))?;
        let hi = add(p(
            "camera.base.hi",
            int(0),
            "OSMP: high 32 bits of the frame's address",
        ))?;
        let size = add(p(
            "camera.size",
            int(0),
            "OSMP: frame size in bytes (0: no frame this step)",
        ))?;
        (Some([lo, hi, size]), None)
    };
    let cam_dims = [
        add(p("camera.width", int(0), "Frame width (px)"))?,
        add(p("camera.height", int(0), "Frame height (px)"))?,
        add(p("camera.stride", int(0), "Bytes per row"))?,
        add(p(
            "camera.format",
            int(1),
            "0 gray8, 1 rgb8, 2 bgr8, 3 rgba8, 4 bgra8",
        ))?,
    ];
    Ok(SensorPorts {
        scan_valid,
        ranges,
        angle_min,
        angle_inc,
        odo_valid,
        odo_v,
        odo_w,
        osmp,
        frame,
        cam_dims,
    })
}
