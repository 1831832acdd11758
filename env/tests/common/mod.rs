//! Helpers shared by the env integration tests.
#![allow(dead_code)]

use m4d_env::{Action, CameraImage, EnvConfig, GlBackend, JointVelocityAction};

/// A small rendering config for tests.
pub fn small_config(backend: GlBackend) -> EnvConfig {
    EnvConfig { image_width: 64, image_height: 64, gl_backend: Some(backend), ..EnvConfig::default() }
}

/// A config without rendering.
pub fn headless_config() -> EnvConfig {
    EnvConfig { render: false, ..EnvConfig::default() }
}

/// A joint-velocity action from its parts.
pub fn joint_action(base: [f64; 3], arm: [f64; 7], gripper: f64, cam_pan: f64) -> Action {
    Action::JointVelocity(JointVelocityAction { base, arm, gripper, cam_pan })
}

/// Standard deviation of the bytes of an image: near zero for a blank one.
pub fn pixel_spread(image: &CameraImage) -> f64 {
    let n = image.rgb.len() as f64;
    let mean = image.rgb.iter().map(|&v| v as f64).sum::<f64>() / n;
    (image.rgb.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Mean absolute difference of two images' bytes.
pub fn mean_abs_difference(a: &CameraImage, b: &CameraImage) -> f64 {
    a.rgb.iter().zip(&b.rgb).map(|(&x, &y)| (x as f64 - y as f64).abs()).sum::<f64>() / a.rgb.len() as f64
}

/// Resident set size of this process in bytes, from /proc/self/statm, after handing the
/// allocator's free pages back to the system (so that only memory in use is counted).
pub fn resident_bytes() -> u64 {
    // SAFETY: malloc_trim has no preconditions; it only releases free memory of the allocator.
    unsafe {
        libc::malloc_trim(0);
    }
    let statm = std::fs::read_to_string("/proc/self/statm").expect("read /proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).expect("resident field").parse().expect("number");
    pages * 4096
}

/// Every camera renders a non-blank image that differs from the other cameras', the same
/// state renders identically twice, and the image has the configured size.
pub fn check_cameras_render(backend: GlBackend) {
    let mut env = m4d_env::Env::new(small_config(backend)).expect("env with rendering");
    assert_eq!(env.gl_backend(), Some(backend));
    let (obs, _) = env.reset(3).expect("reset");
    assert_eq!(obs.images.len(), 3);
    for image in &obs.images {
        assert_eq!((image.width, image.height, image.rgb.len()), (64, 64, 64 * 64 * 3), "{}", image.camera);
        assert!(pixel_spread(image) > 10.0, "camera {} looks blank (spread {:.2})", image.camera, pixel_spread(image));
    }
    for i in 0..3 {
        for j in i + 1..3 {
            let d = mean_abs_difference(&obs.images[i], &obs.images[j]);
            assert!(
                d > 5.0,
                "cameras {} and {} look alike (mean difference {d:.2})",
                obs.images[i].camera,
                obs.images[j].camera
            );
        }
    }
    let again = env.render().expect("render again");
    assert_eq!(again, obs.images, "the same state must render identically");
}
