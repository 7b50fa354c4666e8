//! Vision pipeline benchmark against OpenCV, side by side in one run.
//!
//! `cargo bench -p agrinav-controller --bench vision` times each stage of our pipeline and the
//! whole `VisionPipeline::process` at 640×480 and 1600×1300 (R = 25, one thread), then runs
//! `vision_opencv.py` (next to this file) on the very same pixels with `cv2.setNumThreads(1)`:
//! cvtColor RGB->HSV (8-bit and float), blur, threshold(OTSU) and erode with the diamond kernel.
//! Python comes from `$AGRINAV_PYTHON`, else the workspace `.venv`. Prints a table and JSON.

use agrinav_controller::Config;
use agrinav_controller::pipeline::vision::{VisionPipeline, packed_frame};
use agrinav_controller::vision::OtsuTieRule;
use agrinav_controller::vision::PixelFormat;
use agrinav_controller::vision::erosion::{ErosionScratch, erode_diamond};
use agrinav_controller::vision::hue::hue_plane;
use agrinav_controller::vision::mean_filter::{MeanScratch, mean_filter};
use agrinav_controller::vision::otsu::{PairHistogram, binarize, histogram, otsu_threshold};
use cpu_time::ThreadTime;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

/// A road with a slanted track band and noise (deterministic xorshift).
fn scene(w: usize, h: usize) -> Vec<u8> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut out = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        let centre = w as f64 * (0.5 + 0.15 * (0.5 - y as f64 / h as f64));
        for x in 0..w {
            let on = (x as f64 - centre).abs() < 0.2 * w as f64;
            let base: [i32; 3] = if on { [180, 200, 60] } else { [150, 110, 80] };
            for c in base {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let n = (s % 25) as i32 - 12;
                out.push((c + n).clamp(0, 255) as u8);
            }
        }
    }
    out
}

/// Median thread CPU time (ms) of `f` over `iters` calls after one warm-up call. CPU time, not
/// wall time: on a shared, oversubscribed machine a multi-millisecond call is usually preempted,
/// and wall time would then measure the other processes. The peer script measures the same way
/// (`time.thread_time`). The median wall time is printed alongside.
fn median_ms(iters: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut cpu = Vec::with_capacity(iters);
    let mut wall = Vec::with_capacity(iters);
    for _ in 0..iters {
        let (c, s) = (ThreadTime::now(), Instant::now());
        f();
        wall.push(s.elapsed().as_secs_f64() * 1e3);
        cpu.push(c.elapsed().as_secs_f64() * 1e3);
    }
    cpu.sort_by(f64::total_cmp);
    wall.sort_by(f64::total_cmp);
    WALL.with(|w| w.borrow_mut().push(wall[wall.len() / 2]));
    cpu[cpu.len() / 2]
}

thread_local! {
    static WALL: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

fn main() {
    let radius = 25u32;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let python = std::env::var_os("AGRINAV_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../.venv/bin/python"));
    let script = root.join("benches/vision_opencv.py");
    let mut report = Vec::new();
    for &(w, h, iters) in &[(640usize, 480usize, 300usize), (1600, 1300, 60)] {
        let rgb = scene(w, h);
        let cfg = Config::default()
            .with_overrides(&[format!("vision.diamond_radius_px={radius}")])
            .unwrap();
        let win = cfg.vision.mean_window_for(w as u32, h as u32) as usize;
        let frame = packed_frame(w as u32, h as u32, PixelFormat::Rgb8, &rgb);
        let (mut hue, mut mean, mut bin, mut ero, mut dist) = (
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            ErosionScratch::default(),
        );
        let mut scratch = MeanScratch::default();
        hue_plane(&frame, &mut hue).unwrap();
        mean_filter(&hue, w, h, win, &mut mean, &mut scratch);
        let t_hue = median_ms(iters, || hue_plane(black_box(&frame), &mut hue).unwrap());
        let t_mean = median_ms(iters, || {
            mean_filter(black_box(&hue), w, h, win, &mut mean, &mut scratch)
        });
        let mut cut = 0;
        // The pipeline's histogram (pairs of values, row by row as the mean filter hands them
        // over), checked against the plain one first.
        let mut pairs = PairHistogram::default();
        let (mut plain, mut paired) = ([0u32; 256], [0u32; 256]);
        histogram(&mean, &mut plain);
        mean.chunks_exact(w).for_each(|row| pairs.add(row));
        pairs.finish(&mut paired);
        assert_eq!(plain, paired, "pair histogram differs from the plain one");
        let t_otsu = median_ms(iters, || {
            let mut hist = [0u32; 256];
            for row in black_box(&mean).chunks_exact(w) {
                pairs.add(row);
            }
            pairs.finish(&mut hist);
            cut = otsu_threshold(&hist, OtsuTieRule::First).cut;
            binarize(&mean, cut, true, &mut bin);
        });
        let t_erode = median_ms(iters, || {
            black_box(erode_diamond(
                black_box(&bin),
                w,
                h,
                radius,
                &mut ero,
                &mut dist,
            ));
        });
        let mut pipeline = VisionPipeline::new(&cfg);

        let t_all = median_ms(iters, || {
            black_box(pipeline.process(black_box(&frame)).unwrap());
        });
        let raw = std::env::temp_dir().join(format!("agrinav_bench_{w}x{h}.rgb"));
        std::fs::write(&raw, &rgb).expect("write bench image");
        // Our binary and eroded masks, so the peer can check its erosion gives the same.
        let masks: Vec<u8> = bin.iter().chain(ero.iter()).map(|&v| v * 255).collect();
        std::fs::write(raw.with_extension("masks"), &masks).expect("write masks");
        let out = std::process::Command::new(&python)
            .arg(&script)
            .arg(&raw)
            .args([
                w.to_string(),
                h.to_string(),
                win.to_string(),
                radius.to_string(),
            ])
            .arg(iters.to_string())
            .arg(cut.to_string())
            .output()
            .unwrap_or_else(|e| panic!("running {}: {e}", python.display()));
        let _ = std::fs::remove_file(&raw);
        let _ = std::fs::remove_file(raw.with_extension("masks"));
        assert!(
            out.status.success(),
            "OpenCV peer failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cv = String::from_utf8_lossy(&out.stdout).trim().to_string();
        let ours = format!(
            "{{\"hue_ms\":{t_hue:.4},\"mean_ms\":{t_mean:.4},\"otsu_binarize_ms\":{t_otsu:.4},\"erode_ms\":{t_erode:.4},\"stages_sum_ms\":{:.4},\"process_ms\":{t_all:.4}}}",
            t_hue + t_mean + t_otsu + t_erode
        );
        let wall = WALL.with(|v| std::mem::take(&mut *v.borrow_mut()));
        println!("\n{w}x{h}, mean window {win}, R = {radius}, median thread CPU time of {iters}:");
        println!("  (ours, median wall ms per stage: {wall:.3?})");
        println!("  ours    {ours}");
        println!("  opencv  {cv}");
        report.push(format!(
            "{{\"size\":\"{w}x{h}\",\"window\":{win},\"radius\":{radius},\"ours\":{ours},\"opencv\":{cv}}}"
        ));
        // The two sides must have computed the same masks, or the comparison means nothing.
        assert!(
            cv.contains("\"erode_equal\": true"),
            "cv2.erode of our binary differs from our eroded mask"
        );
    }
    println!("\n[{}]", report.join(","));
}
