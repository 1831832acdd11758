//! Envs made, rendered and dropped on several threads at once, as the workers of a sweep or a
//! collection do: every context of the process shares one Mesa screen, whose software
//! rasteriser crashed when two threads drew at once (a two-job collection died with SIGSEGV in
//! llvmpipe under `mjr_render`), and MuJoCo reloads process-wide OpenGL tables whenever a
//! context is made.

mod common;

use m4d_env::{Env, EnvConfig, GlBackend};

#[test]
fn threads_that_make_render_and_drop_envs_side_by_side_do_not_crash() {
    let threads = 4;
    std::thread::scope(|scope| {
        for k in 0..threads {
            scope.spawn(move || {
                for round in 0..3 {
                    let config = EnvConfig {
                        image_width: 32,
                        image_height: 32,
                        depth: true,
                        ..common::small_config(GlBackend::Egl)
                    };
                    let mut env = Env::new(config).expect("an env with rendering");
                    let (obs, _) = env.reset(k * 100 + round).expect("reset");
                    assert_eq!(obs.images.len(), 3);
                    for t in 0..120 {
                        // the robot turns and drives, so every frame sees the scene anew
                        let phase = (t as f64 + 10.0 * k as f64) * 0.1;
                        let action =
                            common::joint_action([0.3 * phase.cos(), 0.3, 0.8], [0.4 * phase.sin(); 7], 1.0, 0.5);
                        let step = env.step(&action).expect("step");
                        assert_eq!(step.obs.images.len(), 3);
                    }
                    let images = env.render().expect("render");
                    assert!(common::pixel_spread(&images[0]) > 1.0, "blank image");
                }
            });
        }
    });
}
