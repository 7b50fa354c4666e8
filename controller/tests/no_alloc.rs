//! After warm-up, `Controller::step_into` allocates nothing: counted with a global allocator
//! around ~140 steps of full scans and frames (same sizes, same LiDAR pose, as on a robot).

mod common;

use agrinav_controller::Config;
use agrinav_controller::step::{Controller, Outputs};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_after_warm_up_do_not_allocate() {
    let mut steps = common::sequence(140, 720, 160, 120);
    for s in &mut steps {
        if let Some((_, pose)) = s.scan.as_mut() {
            *pose = Some(common::LIDAR_POSE);
        }
    }
    // skip the deliberately malformed inputs and the backwards step: not what a robot sends
    steps.retain(|s| ![50, 80, 120].contains(&(s.time_us / 100_000)) && s.time_us % 100_000 == 0);
    // Warm-up: one pass over the workload lets every buffer reach its high-water mark (the
    // pipelines grow buffers to the largest scan, cluster and frame seen, and keep them).
    // The second pass, same data 60 s later, must not allocate at all.
    let mut ctrl = Controller::new(Config::default()).unwrap();
    let mut out = Outputs::default();
    for s in &steps {
        ctrl.step_into(&s.inputs(), &mut out);
    }
    let shift = 60_000_000;
    let inputs: Vec<_> = steps.iter().map(|s| common::shifted(s, shift)).collect();
    COUNTING.store(true, Ordering::Relaxed);
    for (k, i) in inputs.iter().enumerate() {
        let before = ALLOCS.load(Ordering::Relaxed);
        ctrl.step_into(i, &mut out);
        let n = ALLOCS.load(Ordering::Relaxed) - before;
        if n > 0 {
            eprintln!("step {k}: {n} allocations");
        }
    }
    COUNTING.store(false, Ordering::Relaxed);
    assert_eq!(
        ALLOCS.load(Ordering::Relaxed),
        0,
        "allocations in {} steps",
        inputs.len()
    );
}
