//! Long runs keep resident memory flat: no growth per reset, step or render.

mod common;

use common::{joint_action, resident_bytes, small_config};
use m4d_env::{Env, EnvConfig, GlBackend};

const MIB: f64 = 1024.0 * 1024.0;

// One test function: resident memory is process-wide, so the phases must not run in parallel.
#[test]
fn resident_memory_stays_flat() {
    ten_thousand_steps_with_two_hundred_resets();
    creating_and_dropping_rendering_envs();
}

fn ten_thousand_steps_with_two_hundred_resets() {
    let started = std::time::Instant::now();
    let config = EnvConfig { observe_images: false, ..small_config(GlBackend::Egl) };
    let mut env = Env::new(config).unwrap();
    let mut baseline = 0;
    let mut step = 0usize;
    for episode in 0..200u64 {
        env.reset(episode).unwrap();
        for k in 0..50 {
            let t = (step as f64) * 0.05;
            let action = joint_action([0.2 * t.sin(), 0.1, 0.1 * t.cos()], [0.1 * t.sin(); 7], (k % 2) as f64, 0.2);
            env.step(&action).unwrap();
            if step.is_multiple_of(10) {
                let images = env.render().unwrap();
                assert_eq!(images.len(), 3);
            }
            step += 1;
        }
        if episode == 20 {
            baseline = resident_bytes();
        }
    }
    assert_eq!(step, 10_000);
    let growth = resident_bytes() as f64 - baseline as f64;
    eprintln!(
        "10,000 steps, 200 resets, 1,000 renders in {:.1} s: resident memory {:+.2} MiB after warm-up",
        started.elapsed().as_secs_f64(),
        growth / MIB
    );
    assert!(growth < 8.0 * MIB, "resident memory grew by {:.1} MiB after warm-up", growth / MIB);
}

fn creating_and_dropping_rendering_envs() {
    let make = || {
        let mut env = Env::new(small_config(GlBackend::Egl)).unwrap();
        env.reset(0).unwrap();
        env.render().unwrap();
    };
    // warm-up: the allocator settles its thresholds and heap layout over the first lifetimes
    for _ in 0..10 {
        make();
    }
    let baseline = resident_bytes();
    for _ in 0..40 {
        make();
    }
    let growth = resident_bytes() as f64 - baseline as f64;
    eprintln!("40 rendering env lifetimes: resident memory {:+.2} MiB", growth / MIB);
    // Each lifetime allocates a 16 MiB MuJoCo arena and a GL context with 640x640 buffers
    // (over 3 MiB): a leak of either would add over 120 MiB here. glibc may keep one or two
    // freed arenas mapped (16 MiB each) even after the trim, which is not a leak.
    assert!(growth < 40.0 * MIB, "40 env lifetimes grew resident memory by {:.1} MiB", growth / MIB);
}
