//! Rendering through EGL (Mesa's software device on CPU machines).

mod common;

use common::{mean_abs_difference, small_config};
use m4d_env::{Env, EnvConfig, EnvError, GlBackend, VisualProfile};

#[test]
fn every_camera_renders_a_distinct_non_blank_image() {
    common::check_cameras_render(GlBackend::Egl);
}

#[test]
fn an_image_larger_than_the_offscreen_buffer_is_an_error() {
    let config = EnvConfig { image_width: 2048, image_height: 64, ..small_config(GlBackend::Egl) };
    match Env::new(config) {
        Err(EnvError::ImageSize { width: 2048, height: 64, max_width: 1280, max_height: 960 }) => {}
        other => panic!("expected ImageSize, got {other:?}"),
    }
}

#[test]
fn the_quality_profile_renders_differently_from_the_fast_one() {
    let mut fast = Env::new(small_config(GlBackend::Egl)).unwrap();
    let mut quality = Env::new(EnvConfig { profile: VisualProfile::Quality, ..small_config(GlBackend::Egl) }).unwrap();
    let (a, _) = fast.reset(0).unwrap();
    let (b, _) = quality.reset(0).unwrap();
    assert_eq!(a.proprio(), b.proprio(), "profiles change visuals only");
    let rear = |o: &m4d_env::Observation| o.image("rear").unwrap().clone();
    assert!(mean_abs_difference(&rear(&a), &rear(&b)) > 0.5);
}

#[test]
fn depth_images_hold_distances_in_metres() {
    let mut env = Env::new(EnvConfig { depth: true, ..small_config(GlBackend::Egl) }).unwrap();
    let (obs, _) = env.reset(0).unwrap();
    let front = obs.image("front").unwrap();
    let depth = front.depth.as_ref().expect("depth requested");
    assert_eq!(depth.len(), 64 * 64);
    assert!(depth.iter().all(|d| d.is_finite() && *d > 0.0));
    // the front camera looks 20 degrees down from 0.4 m: the floor at the bottom row is near
    let bottom_centre = depth[63 * 64 + 32];
    assert!((0.4..2.0).contains(&bottom_centre), "floor distance {bottom_centre}");
}

#[test]
fn kitchen_cameras_render_too() {
    let mut env = Env::new(EnvConfig { scene: m4d_env::SceneId::Kitchen, ..small_config(GlBackend::Egl) }).unwrap();
    let (obs, _) = env.reset(1).unwrap();
    assert!(obs.images.iter().all(|i| common::pixel_spread(i) > 10.0));
}
