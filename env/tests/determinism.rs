//! The same seed and the same actions give bit-identical episodes, images included.

mod common;

use common::{joint_action, small_config};
use m4d_env::{Env, GlBackend, ObjectKind};

fn episode_digests(env: &mut Env, seed: u64) -> Vec<String> {
    let (obs, _) = env.reset(seed).unwrap();
    let mut digests = vec![obs.digest()];
    for k in 0..12 {
        let t = k as f64 * 0.3;
        let action = joint_action(
            [0.3, 0.1 * t.sin(), 0.2],
            [0.2 * t.cos(), 0.1, -0.1, 0.2, 0.0, -0.1, 0.3],
            (k % 2) as f64,
            0.4,
        );
        digests.push(env.step(&action).unwrap().obs.digest());
    }
    digests
}

#[test]
fn same_seed_same_actions_same_observations() {
    let mut env = Env::new(small_config(GlBackend::Egl)).unwrap();
    let first = episode_digests(&mut env, 7);
    let second = episode_digests(&mut env, 7);
    assert_eq!(first, second, "a second episode in the same env");
    let mut other_env = Env::new(small_config(GlBackend::Egl)).unwrap();
    assert_eq!(first, episode_digests(&mut other_env, 7), "a fresh env");
}

#[test]
fn different_seeds_start_differently() {
    let mut env = Env::new(small_config(GlBackend::Egl)).unwrap();
    let (a, _) = env.reset(1).unwrap();
    let (b, _) = env.reset(2).unwrap();
    assert_ne!(a.base_pose, b.base_pose);
    assert_ne!(a.digest(), b.digest());
}

#[test]
fn the_chosen_object_is_on_its_table_and_the_others_are_off_stage() {
    for object in ObjectKind::ALL {
        let mut env = Env::new(m4d_env::EnvConfig { object, ..common::headless_config() }).unwrap();
        env.reset(0).unwrap();
        for _ in 0..5 {
            env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap();
        }
        let physics = env.physics();
        for other in ObjectKind::ALL {
            let joint = physics.id_of("joint", mujoco_rs::prelude::MjtObjBase::mjOBJ_JOINT, other.name()).unwrap();
            let pose = physics.free_body_pose(joint);
            if other == object {
                assert!((pose.pos[0] - 2.78).abs() < 0.1 && pose.pos[1].abs() < 0.1, "{:?} at {:?}", other, pose.pos);
                assert!(
                    (pose.pos[2] - (0.75 + other.rest_height())).abs() < 0.01,
                    "{:?} rests on the table: z = {}",
                    other,
                    pose.pos[2]
                );
            } else {
                assert!(pose.pos[1] < -30.0, "{other:?} waits off stage");
            }
        }
    }
}
