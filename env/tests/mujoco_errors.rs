//! MuJoCo's fatal errors reach the caller as errors or truncations, and what would make one
//! in the renderer is refused first; the process lives on.

mod common;

use std::path::{Path, PathBuf};

use common::{headless_config, joint_action};
use m4d_env::{Env, EnvConfig};

/// A copy of the shipped MJCF tree with `edit` applied to the two-table scene.
fn edited_scene(dir: &Path, edit: impl Fn(&str) -> String) -> PathBuf {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("../mjcf");
    for sub in ["robot", "scenes", "objects"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        for entry in std::fs::read_dir(source.join(sub)).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), dir.join(sub).join(entry.file_name())).unwrap();
        }
    }
    let scene = dir.join("scenes/two_table.xml");
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, edit(&text)).unwrap();
    scene
}

#[test]
fn an_arena_out_of_memory_is_a_status_and_the_process_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let scene = edited_scene(dir.path(), |t| {
        t.replacen(r#"<mujoco model="two_table">"#, r#"<mujoco model="two_table"><size memory="20K"/>"#, 1)
    });
    let config = EnvConfig { mjcf: Some(scene), ..headless_config() };
    match Env::new(config) {
        // too small even for the data: refused with MuJoCo's reason
        Err(error) => assert!(error.to_string().contains("MuJoCo error"), "{error}"),
        // or the first steps run out: the episode is truncated with the reason
        Ok(mut env) => {
            env.reset(0).unwrap();
            let step = env.step(&joint_action([0.2, 0.0, 0.0], [0.0; 7], 1.0, 0.0)).unwrap();
            let reason = step.info.truncation.unwrap_or_default();
            assert!(step.truncated && reason.contains("MuJoCo error"), "{reason}");
            // the env stays usable: a new episode resets the error
            assert!(env.reset(1).is_ok());
        }
    }
    // the process is alive and a normal env still works
    let mut env = Env::new(headless_config()).unwrap();
    env.reset(0).unwrap();
    assert!(!env.step(&joint_action([0.0; 3], [0.0; 7], 1.0, 0.0)).unwrap().truncated);
}

#[test]
fn an_offscreen_buffer_the_driver_refuses_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let scene = edited_scene(dir.path(), |t| t.to_owned());
    let common = dir.path().join("scenes/common.xml");
    let text = std::fs::read_to_string(&common).unwrap();
    std::fs::write(
        &common,
        text.replacen(r#"offwidth="1280" offheight="960""#, r#"offwidth="100000" offheight="100000""#, 1),
    )
    .unwrap();
    let config =
        EnvConfig { mjcf: Some(scene), image_width: 4096, image_height: 4096, render: true, ..EnvConfig::default() };
    let error = Env::new(config).expect_err("a 100000 px offscreen buffer");
    let text = error.to_string();
    assert!(text.contains("offwidth") && text.contains("100000x100000"), "{text}");
}
