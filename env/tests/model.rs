//! The compiled scenes hold the robot as specified: joints, actuators, cameras, limits, masses.

use m4d_controllers::panda;
use m4d_env::robot::{ARM_JOINTS, BASE_JOINTS, CAMERAS, FINGER_JOINTS};
use m4d_env::{EnvError, ModelSource, Physics, SceneId};
use mujoco_rs::prelude::*;

fn load(scene: SceneId) -> MjModel {
    ModelSource::Embedded(scene).load().expect("scene compiles")
}

#[test]
fn both_scenes_have_the_robot_joints_actuators_and_cameras() {
    for scene in SceneId::ALL {
        let model = load(scene);
        let has = |obj, name: &str| model.name_to_id(obj, name).is_some();
        for joint in BASE_JOINTS.iter().chain(&ARM_JOINTS).chain(&FINGER_JOINTS).chain(&["cam_pan"]) {
            assert!(has(MjtObjBase::mjOBJ_JOINT, joint), "{scene}: joint {joint}");
        }
        for actuator in BASE_JOINTS.iter().chain(&ARM_JOINTS).chain(&["gripper", "cam_pan"]) {
            assert!(has(MjtObjBase::mjOBJ_ACTUATOR, actuator), "{scene}: actuator {actuator}");
        }
        for camera in CAMERAS {
            assert!(has(MjtObjBase::mjOBJ_CAMERA, camera), "{scene}: camera {camera}");
        }
        for site in ["ee", "lidar_front", "lidar_rear", "base_center"] {
            assert!(has(MjtObjBase::mjOBJ_SITE, site), "{scene}: site {site}");
        }
        assert_eq!(model.ffi().nu, 12, "{scene}: 3 base + 7 arm + gripper + camera pan actuators");
        Physics::new(model, scene.name()).expect("robot index");
    }
}

#[test]
fn scene_specific_elements_exist() {
    let two_table = load(SceneId::TwoTable);
    for body in ["table_a", "table_b", "container", "banana", "croissant", "eggplant", "obstacle_0"] {
        assert!(two_table.name_to_id(MjtObjBase::mjOBJ_BODY, body).is_some(), "two_table: {body}");
    }
    let kitchen = load(SceneId::Kitchen);
    for body in ["counter", "stove", "pot", "microwave", "microwave_door", "table", "target_mark"] {
        assert!(kitchen.name_to_id(MjtObjBase::mjOBJ_BODY, body).is_some(), "kitchen: {body}");
    }
    let door = kitchen.name_to_id(MjtObjBase::mjOBJ_JOINT, "door").expect("door hinge");
    assert_eq!(kitchen.jnt_type()[door], MjtJoint::mjJNT_HINGE);
    assert!(kitchen.name_to_id(MjtObjBase::mjOBJ_GEOM, "handle").is_some());
}

#[test]
fn panda_limits_and_masses_match_the_published_values() {
    let model = load(SceneId::TwoTable);
    for (i, name) in ARM_JOINTS.iter().enumerate() {
        let joint = model.name_to_id(MjtObjBase::mjOBJ_JOINT, name).unwrap();
        assert!(model.jnt_limited()[joint], "{name} limited");
        assert_eq!(model.jnt_range()[joint], [panda::Q_MIN[i], panda::Q_MAX[i]], "{name} range");
        let actuator = model.name_to_id(MjtObjBase::mjOBJ_ACTUATOR, name).unwrap();
        assert_eq!(
            model.actuator_ctrlrange()[actuator],
            [-panda::QD_MAX[i], panda::QD_MAX[i]],
            "{name} velocity limit"
        );
        let body = model.name_to_id(MjtObjBase::mjOBJ_BODY, &format!("link{}", i + 1)).unwrap();
        assert!((model.body_mass()[body] - panda::LINK_MASSES[i]).abs() < 1e-12, "link{} mass", i + 1);
    }
    let hand = model.name_to_id(MjtObjBase::mjOBJ_BODY, "hand").unwrap();
    assert!((model.body_mass()[hand] - panda::HAND_MASS).abs() < 1e-12);
    for finger in FINGER_JOINTS {
        let joint = model.name_to_id(MjtObjBase::mjOBJ_JOINT, finger).unwrap();
        assert_eq!(model.jnt_range()[joint], [0.0, panda::FINGER_TRAVEL]);
    }
}

#[test]
fn every_robot_link_has_a_collision_geom() {
    let model = load(SceneId::TwoTable);
    let base = model.name_to_id(MjtObjBase::mjOBJ_BODY, "base").unwrap();
    for body in 0..model.ffi().nbody as usize {
        if model.body_rootid()[body] as usize != base {
            continue;
        }
        let (adr, num) = (model.body_geomadr()[body], model.body_geomnum()[body]);
        let colliding = (0..num.max(0)).any(|k| {
            let g = (adr + k) as usize;
            model.geom_contype()[g] != 0 || model.geom_conaffinity()[g] != 0
        });
        let name = model.id_to_name(MjtObjBase::mjOBJ_BODY, body).unwrap_or("?");
        assert!(colliding, "robot body {name} has no collision geom");
    }
}

#[test]
fn a_missing_mjcf_file_is_named() {
    let path = std::path::PathBuf::from("/nonexistent/scene.xml");
    match ModelSource::File(path.clone()).load() {
        Err(EnvError::MjcfUnreadable { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected MjcfUnreadable, got {other:?}"),
    }
}

#[test]
fn a_malformed_mjcf_names_the_file_and_mujocos_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.xml");
    std::fs::write(&path, "<mujoco><worldbody><geom type=\"sphere\" size=\"-1\"></worldbody></mujoco>").unwrap();
    let message = ModelSource::File(path.clone()).load().unwrap_err().to_string();
    assert!(message.contains(&path.display().to_string()), "{message}");
    assert!(message.to_lowercase().contains("error") || message.contains("XML"), "{message}");
}

#[test]
fn an_mjcf_without_the_robot_names_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.xml");
    std::fs::write(&path, "<mujoco><worldbody><geom type=\"plane\" size=\"1 1 1\"/></worldbody></mujoco>").unwrap();
    let model = ModelSource::File(path.clone()).load().unwrap();
    let message = Physics::new(model, &path.display().to_string()).unwrap_err().to_string();
    assert!(message.contains("missing joint named 'base_x'"), "{message}");
    assert!(message.contains("empty.xml"), "{message}");
}
