//! Leaving the geoms out of a camera's view out of its draw, and drawing the rest nearest first,
//! changes no pixel.

mod common;

use common::{headless_config, joint_action};
use m4d_env::{Env, EnvConfig, GlBackend, Renderer, SceneId, THIRD_PERSON_CAMERA, TaskId, VisualProfile};

/// Renders `steps` states of a moving robot through two renderers, one culling and ordering and
/// one drawing every geom in the scene's order, and returns the geoms the robot cameras drew
/// with and without culling, summed over the states.
fn compare(scene: SceneId, task: TaskId, profile: VisualProfile, steps: usize) -> (usize, usize) {
    let mut env = Env::new(EnvConfig { scene, task: Some(task), profile, ..headless_config() }).unwrap();
    env.reset(3).unwrap();
    let cameras: Vec<(String, usize)> = ["wrist", "front", "rear", THIRD_PERSON_CAMERA]
        .iter()
        .map(|&name| (name.to_owned(), env.physics().robot().camera(name).unwrap()))
        .collect();
    let model = env.physics().model();
    let mut culled = Renderer::new(model, GlBackend::Egl, &cameras, 80, 60, true).unwrap();
    let mut whole = Renderer::new(model, GlBackend::Egl, &cameras, 80, 60, true).unwrap();
    whole.set_culling(false);
    let robot_cameras = |r: &Renderer| r.drawn_geoms()[..3].iter().sum::<usize>();
    let mut drawn = (0, 0);
    for step in 0..steps {
        let turn = if step % 6 < 3 { 1.0 } else { -1.0 };
        let action = joint_action([0.3, 0.2 * turn, 0.8 * turn], [0.6 * turn, 0.4, 0.0, -0.5, 0.0, 0.5, 0.3], 0.0, 0.5);
        env.step(&action).unwrap();
        let data = env.physics_mut().data_mut();
        let a = culled.render(data).unwrap();
        let b = whole.render(data).unwrap();
        for (a, b) in a.iter().zip(&b) {
            let changed = a.rgb.iter().zip(&b.rgb).filter(|(x, y)| x != y).count();
            assert_eq!(changed, 0, "{} at step {step}: culling changed {changed} bytes of the image", a.camera);
            assert!(a.depth == b.depth, "{} at step {step}: culling changed the depth image", a.camera);
        }
        drawn.0 += robot_cameras(&culled);
        drawn.1 += robot_cameras(&whole);
    }
    drawn
}

#[test]
fn culled_and_ordered_images_equal_whole_ones_bit_for_bit() {
    let tasks = [
        (SceneId::TwoTable, TaskId::PickPlaceEasy),
        (SceneId::Kitchen, TaskId::PickPlaceKitchen),
        (SceneId::Kitchen, TaskId::OpenDoorKitchen),
    ];
    for (scene, task) in tasks {
        let (culled, whole) = compare(scene, task, VisualProfile::Fast, 30);
        // the robot cameras see part of the scene, so many of their draws are left out
        assert!(2 * culled < whole, "{scene:?}: the robot cameras drew {culled} geoms of {whole}");
    }
}

#[test]
fn scenes_with_shadows_are_drawn_whole() {
    let (culled, whole) = compare(SceneId::TwoTable, TaskId::PickPlaceEasy, VisualProfile::Quality, 3);
    assert_eq!(culled, whole, "with shadows every camera draws every geom");
}
