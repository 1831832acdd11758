//! Bad input is rejected with an error that names it, and leaves the env unchanged.

mod common;

use common::{headless_config, joint_action};
use m4d_env::{Action, ActionMode, Env, EnvConfig, EnvError, GlBackend};

fn started_env() -> Env {
    let mut env = Env::new(headless_config()).unwrap();
    env.reset(0).unwrap();
    env.step(&joint_action([0.2, 0.0, 0.0], [0.1; 7], 1.0, 0.0)).unwrap();
    env
}

#[test]
fn a_nan_action_is_rejected_naming_the_field_and_changes_nothing() {
    let mut env = started_env();
    let before = env.physics().snapshot();
    let mut arm = [0.0; 7];
    arm[4] = f64::NAN;
    match env.step(&joint_action([0.0; 3], arm, 1.0, 0.0)) {
        Err(EnvError::NonFiniteAction { field: "arm", index: 4, .. }) => {}
        other => panic!("expected NonFiniteAction for arm[4], got {other:?}"),
    }
    assert_eq!(env.physics().snapshot(), before, "state unchanged");
    let error = env.step(&joint_action([0.0, f64::INFINITY, 0.0], [0.0; 7], 1.0, 0.0)).unwrap_err();
    assert!(error.to_string().contains("'base'[1] is inf"), "{error}");
    assert_eq!(env.physics().snapshot(), before);
    // the env is still usable
    env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap();
}

#[test]
fn a_wrong_length_action_names_the_expected_layout() {
    let error = Action::from_flat(ActionMode::JointVelocity, &[0.0; 11]).unwrap_err();
    match &error {
        EnvError::ActionLength { got: 11, expected: 12, .. } => {}
        other => panic!("expected ActionLength, got {other:?}"),
    }
    assert!(error.to_string().contains("base vx, vy, wz"), "{error}");
}

#[test]
fn an_out_of_range_action_is_clipped_and_reported() {
    let mut env = started_env();
    let step = env.step(&joint_action([3.0, 0.0, 0.0], [0.0, 0.0, 9.0, 0.0, 0.0, 0.0, 0.0], 1.5, 0.0)).unwrap();
    assert_eq!(step.info.action_clipped, vec!["base", "arm", "gripper"]);
    let step = env.step(&joint_action([0.1, 0.0, 0.0], [0.0; 7], 1.0, 0.0)).unwrap();
    assert!(step.info.action_clipped.is_empty());
    // the base moved at most at the clipped speed (0.5 m/s for 0.1 s, plus slack for the servo)
}

#[test]
fn step_before_reset_is_an_error() {
    let mut env = Env::new(headless_config()).unwrap();
    let error = env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap_err();
    assert!(error.to_string().contains("before reset"), "{error}");
}

#[test]
fn an_unknown_gl_backend_lists_the_valid_ones() {
    let error = GlBackend::parse("glfw").unwrap_err().to_string();
    assert!(error.contains("MUJOCO_GL='glfw'") && error.contains("egl, osmesa"), "{error}");
}

#[test]
fn invalid_rates_are_rejected_naming_the_field() {
    let config = EnvConfig { control_dt: 0.003, ..headless_config() };
    let error = Env::new(config).unwrap_err().to_string();
    assert!(error.contains("control_dt") && error.contains("multiple of physics_dt"), "{error}");
    let config = EnvConfig { env_dt: 0.015, ..headless_config() };
    assert!(Env::new(config).unwrap_err().to_string().contains("env_dt"));
    let config = EnvConfig { physics_dt: f64::NAN, ..headless_config() };
    assert!(Env::new(config).unwrap_err().to_string().contains("physics_dt"));
}

#[test]
fn unknown_cameras_and_names_list_the_valid_ones() {
    let config = EnvConfig { cameras: vec!["top".into()], ..common::small_config(GlBackend::Egl) };
    let error = Env::new(config).unwrap_err().to_string();
    assert!(error.contains("unknown camera 'top'") && error.contains("wrist"), "{error}");
    let config = EnvConfig {
        cameras: vec!["wrist".into(), "front".into(), "wrist".into()],
        ..common::small_config(GlBackend::Egl)
    };
    let error = Env::new(config).unwrap_err().to_string();
    assert!(error.contains("cameras") && error.contains("'wrist' is listed twice"), "{error}");
    let error = m4d_env::SceneId::parse("garage").unwrap_err().to_string();
    assert!(error.contains("two_table, kitchen"), "{error}");
    let error = m4d_env::ObjectKind::parse("apple").unwrap_err().to_string();
    assert!(error.contains("banana, croissant, eggplant"), "{error}");
}

#[test]
fn config_files_with_unknown_fields_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("env.toml");
    std::fs::write(&path, "scene = \"kitchen\"\nimage_widht = 96\n").unwrap();
    let error = EnvConfig::from_file(&path).unwrap_err().to_string();
    assert!(error.contains("env.toml") && error.contains("image_widht"), "{error}");
    std::fs::write(&path, "scene = \"kitchen\"\nimage_width = 96\n").unwrap();
    let config = EnvConfig::from_file(&path).unwrap();
    assert_eq!((config.scene, config.image_width), (m4d_env::SceneId::Kitchen, 96));
}

#[test]
fn a_physics_divergence_truncates_the_episode_with_a_reason() {
    let mut env = started_env();
    let base_dof = env.physics().robot().base[0].dof;
    env.physics_mut().data_mut().qvel_mut()[base_dof] = f64::NAN;
    let step = env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap();
    assert!(step.truncated);
    let reason = step.info.truncation.expect("reason");
    assert!(reason.contains("physics diverged"), "{reason}");
    let error = env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap_err();
    assert!(error.to_string().contains("call reset"), "{error}");
    env.reset(1).unwrap();
    assert!(!env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap().truncated);
}

#[test]
fn a_huge_velocity_is_caught_as_divergence() {
    let mut env = started_env();
    let dof = env.physics().robot().arm[1].dof;
    env.physics_mut().data_mut().qvel_mut()[dof] = 1e12;
    let step = env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap();
    assert!(step.truncated, "{:?}", step.info);
    assert!(step.info.truncation.unwrap().contains("physics diverged"));
}

#[test]
fn the_time_limit_truncates() {
    let mut env = Env::new(EnvConfig { max_episode_steps: 3, ..headless_config() }).unwrap();
    env.reset(0).unwrap();
    let action = joint_action([0.0; 3], [0.0; 7], 1.0, 0.0);
    assert!(!env.step(&action).unwrap().truncated);
    assert!(!env.step(&action).unwrap().truncated);
    let last = env.step(&action).unwrap();
    assert!(last.truncated && last.info.truncation.unwrap().contains("time limit"));
}

#[test]
fn rates_beyond_what_mujoco_integrates_for_this_model_are_refused() {
    for (config, field) in [
        (EnvConfig { physics_dt: 1.0, control_dt: 1.0, env_dt: 1.0, ..headless_config() }, "physics_dt"),
        (EnvConfig { physics_dt: 0.01, control_dt: 0.01, ..headless_config() }, "physics_dt"),
        (EnvConfig { control_dt: 0.5, env_dt: 0.5, ..headless_config() }, "control_dt"),
        (EnvConfig { env_dt: 10.0, ..headless_config() }, "env_dt"),
    ] {
        let error = Env::new(config).unwrap_err().to_string();
        assert!(error.contains(field) && error.contains("expected a period in"), "{error}");
    }
    let config = EnvConfig { lidar: true, lidar_beams: 1_000_000_000_000, ..headless_config() };
    let error = Env::new(config).unwrap_err().to_string();
    assert!(error.contains("lidar_beams") && error.contains("4096"), "{error}");
}

#[test]
fn a_finite_but_absurd_state_is_caught_at_the_step_it_appears() {
    let mut env = started_env();
    let joint = env.physics().robot().arm[3];
    // joint 4 two radians past its lower limit, which no servo or contact puts it at
    env.physics_mut().data_mut().qpos_mut()[joint.qpos] = -5.0;
    let step = env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap();
    let reason = step.info.truncation.clone().unwrap_or_default();
    assert!(step.truncated && reason.contains("joint4") && reason.contains("diverged"), "{reason}");
    assert_eq!(step.info.step, 2, "at the step it happens");
}
