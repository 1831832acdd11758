//! Rendering through OSMesa. A separate test binary: MuJoCo binds one OpenGL loader per
//! process, so EGL and OSMesa cannot share one.

mod common;

use m4d_env::{Env, GlBackend};

#[test]
fn every_camera_renders_a_distinct_non_blank_image() {
    common::check_cameras_render(GlBackend::Osmesa);
}

#[test]
fn egl_is_refused_once_the_process_renders_with_osmesa() {
    let _osmesa = Env::new(common::small_config(GlBackend::Osmesa)).unwrap();
    let error = Env::new(common::small_config(GlBackend::Egl)).unwrap_err().to_string();
    assert!(error.contains("already renders with osmesa"), "{error}");
}
