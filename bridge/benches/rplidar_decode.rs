//! RPLIDAR serial decoding throughput: bytes of a scan stream → nodes → rotations (and → the
//! rplidar_ros LaserScan), one core. Target: over 100 × the S2's 32 000 samples/s.
//!
//! `cargo bench -p agrinav-bridge --bench rplidar_decode`; throughput is in samples (elements).

use agrinav_bridge::rplidar::capsule::CapsuleKind;
use agrinav_bridge::rplidar::{
    Format, LaserScanBuilder, LaserScanParams, Resync, StreamDecoder, encode,
};
use agrinav_controller::lidar::Scan;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

const TURNS: usize = 10;

fn dist_mm(k: usize) -> u16 {
    (800 + (k * 37) % 5000) as u16
}

fn dense_stream() -> (Vec<u8>, u64) {
    let mut out = Vec::new();
    for k in 0..TURNS * 80 {
        let d: [u16; 40] = std::array::from_fn(|j| dist_mm(k * 40 + j));
        encode::dense_capsule(((k as u32 * 288) % 23040) as u16, k == 0, &d, &mut out);
    }
    (out, (TURNS * 3200) as u64)
}

fn ultra_dense_stream() -> (Vec<u8>, u64) {
    let mut out = Vec::new();
    // 64 samples per capsule, 50 capsules per turn: 7.2° per capsule.
    for k in 0..TURNS * 50 {
        let s: [(u32, u8); 64] = std::array::from_fn(|j| (u32::from(dist_mm(k * 64 + j)), 40));
        encode::ultra_dense_capsule(
            k as u32,
            ((k as u32 * 460) % 23040) as u16,
            k == 0,
            &s,
            &mut out,
        );
    }
    (out, (TURNS * 3200) as u64)
}

fn standard_stream() -> (Vec<u8>, u64) {
    let mut out = Vec::new();
    for k in 0..TURNS * 1600 {
        let a = (k % 1600) as u32 * 360 * 64 / 1600;
        encode::standard_node(k % 1600 == 0, 47, a, dist_mm(k) * 4, &mut out);
    }
    (out, (TURNS * 1600) as u64)
}

fn decode_all(dec: &mut StreamDecoder, mut bytes: &[u8]) -> usize {
    let mut rotations = 0;
    while !bytes.is_empty() {
        let f = dec.feed(bytes);
        bytes = &bytes[f.consumed..];
        if f.rotation_ready {
            rotations += dec.take_rotation().map_or(0, |r| r.len().min(1));
        }
    }
    rotations
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("rplidar_decode");
    let streams = [
        (
            "dense_0x85",
            Format::Capsule(CapsuleKind::Dense),
            dense_stream(),
        ),
        (
            "ultra_dense_0x86",
            Format::Capsule(CapsuleKind::UltraDense),
            ultra_dense_stream(),
        ),
        ("standard_0x81", Format::Standard, standard_stream()),
    ];
    for (name, format, (bytes, samples)) in &streams {
        g.throughput(Throughput::Elements(*samples));
        for (pname, policy) in [("robust", Resync::Robust), ("sdk", Resync::Sdk)] {
            g.bench_function(format!("{name}/{pname}"), |b| {
                b.iter(|| {
                    let mut dec = StreamDecoder::new(*format, 31, policy);
                    black_box(decode_all(&mut dec, black_box(bytes)))
                })
            });
        }
    }
    // Decoding plus the rplidar_ros LaserScan of every rotation (angle compensation, 3560 beams).
    let (bytes, samples) = dense_stream();
    g.throughput(Throughput::Elements(samples));
    g.bench_function("dense_0x85/robust+laserscan", |b| {
        let mut builder = LaserScanBuilder::new(LaserScanParams::s2(31.25, 30.0));
        let mut scan = Scan::default();
        b.iter(|| {
            let mut dec =
                StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Robust);
            let mut rest = &bytes[..];
            while !rest.is_empty() {
                let f = dec.feed(rest);
                rest = &rest[f.consumed..];
                if f.rotation_ready {
                    builder.build(dec.rotation(), 0, &mut scan).expect("scan");
                    black_box(&scan);
                }
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
