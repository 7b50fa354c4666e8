//! LiDAR benchmarks (issue 2 item 8):
//! * the whole LiDAR pipeline on an RPLIDAR S2-sized scan (3200 beams) of an orchard-like scene
//!   with the six 20 cm tubes of §5.2 and two tree rows;
//! * density-peak clustering alone at 500, 3200 and 10 000 points, fast vs the O(n²) reference,
//!   and the d_c quantile alone (grid search vs sorting all pairs), in the same run.
//!
//! Run: `cargo bench -p agrinav-controller --bench lidar`

use agrinav_controller::Config;
use agrinav_controller::cluster::reference::{cutoff_brute_force, dpc_brute_force};
use agrinav_controller::cluster::{ClusterConfig, DensityPeaks};
use agrinav_controller::lidar::synthetic::{clustered_points, scan_circles, six_tubes, tree_rows};
use agrinav_controller::math::Point2;
use agrinav_controller::pipeline::lidar::{LidarPipeline, PlannerRequest};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn pipeline(c: &mut Criterion) {
    let mut world = six_tubes();
    world.extend(tree_rows());
    let scan = scan_circles(Point2::origin(), 0.0, &world, 3200, 0.003, 0.002, 11);
    let mut p = LidarPipeline::new(&Config::default());
    let req = PlannerRequest::default();
    let out = p.process(&scan.view(), &req).unwrap();
    assert_eq!(out.obstacles.len(), 6);
    eprintln!(
        "pipeline scene: {} valid points, {} in the ROI, {} obstacles",
        out.points.len(),
        out.roi_points,
        out.obstacles.len()
    );
    c.bench_function("lidar_pipeline/3200_beams_six_tubes", |b| {
        b.iter(|| {
            black_box(p.process(black_box(&scan.view()), &req).unwrap().speed_mps);
        })
    });
}

fn dpc(c: &mut Criterion) {
    let cfg = ClusterConfig::default();
    let mut g = c.benchmark_group("dpc");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    for n in [500usize, 3200, 10_000] {
        let pts = clustered_points(n, 42);
        let mut fast = DensityPeaks::default();
        // The benchmark is only meaningful if both compute the same thing.
        let reference = dpc_brute_force(&pts, &cfg);
        assert_eq!(
            fast.run(&pts, &cfg),
            &reference,
            "fast != brute force at n = {n}"
        );
        eprintln!(
            "dpc n = {n}: d_c = {:.4} m, {} clusters",
            reference.dc_m,
            reference.centres.len()
        );
        g.bench_with_input(BenchmarkId::new("fast", n), &pts, |b, pts| {
            b.iter(|| black_box(fast.run(black_box(pts), &cfg).centres.len()))
        });
        g.bench_with_input(BenchmarkId::new("brute_force", n), &pts, |b, pts| {
            b.iter(|| black_box(dpc_brute_force(black_box(pts), &cfg).centres.len()))
        });
        g.bench_with_input(BenchmarkId::new("dc_fast", n), &pts, |b, pts| {
            b.iter(|| black_box(fast.cutoff_distance(black_box(pts), cfg.dc_quantile)))
        });
        // At 10 000 points sorting all 5·10⁷ pairs alone takes seconds; the full brute-force run
        // above already includes it, so the d_c-only reference stops at 3200.
        if n <= 3200 {
            g.bench_with_input(BenchmarkId::new("dc_brute_force", n), &pts, |b, pts| {
                b.iter(|| black_box(cutoff_brute_force(black_box(pts), cfg.dc_quantile)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, pipeline, dpc);
criterion_main!(benches);
