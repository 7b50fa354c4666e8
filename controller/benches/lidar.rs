//! LiDAR benchmarks (issue 2 item 8):
//! * the whole LiDAR pipeline on an RPLIDAR S2-sized scan (3200 beams) of an orchard-like scene
//!   with the six 20 cm tubes of §5.2 and two tree rows;
//! * density-peak clustering alone at 500, 3200 and 10 000 points, fast vs the O(n²) reference,
//!   and the d_c quantile alone (grid search vs sorting all pairs), in the same run.
//!
//! Run: `cargo bench -p agrinav-controller --bench lidar`
//!
//! Times are the benchmark thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), not wall time: the
//! project machine is shared by several engineers' builds, and CPU time is what "on one core"
//! means whatever else runs.

use agrinav_controller::Config;
use agrinav_controller::cluster::reference::{cutoff_brute_force, dpc_brute_force};
use agrinav_controller::cluster::{ClusterConfig, DensityPeaks};
use agrinav_controller::lidar::synthetic::{clustered_points, scan_circles, six_tubes, tree_rows};
use agrinav_controller::math::Point2;
use agrinav_controller::pipeline::lidar::{LidarPipeline, PlannerRequest};
use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

/// Thread CPU time as a criterion measurement.
struct ThreadCpu;

/// Formats nanoseconds with a unit that suits the typical value.
struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = match typical {
            t if t < 1e3 => (1.0, "ns"),
            t if t < 1e6 => (1e-3, "µs"),
            t if t < 1e9 => (1e-6, "ms"),
            _ => (1e-9, "s"),
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }
    fn scale_throughputs(
        &self,
        _typical: f64,
        _t: &Throughput,
        _values: &mut [f64],
    ) -> &'static str {
        "ns"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for ThreadCpu {
    type Intermediate = cpu_time::ThreadTime;
    type Value = Duration;
    fn start(&self) -> Self::Intermediate {
        cpu_time::ThreadTime::now()
    }
    fn end(&self, i: Self::Intermediate) -> Self::Value {
        i.elapsed()
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

fn pipeline(c: &mut Criterion<ThreadCpu>) {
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

fn dpc(c: &mut Criterion<ThreadCpu>) {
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

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = pipeline, dpc
}
criterion_main!(benches);
