//! Criterion benchmarks of the env: one step without rendering against the bare `mj_step`
//! calls it makes, and one three-camera render at 128 px in the fast profile.
#![allow(missing_docs)] // criterion's macros generate undocumented functions

use criterion::{Criterion, criterion_group, criterion_main};
use m4d_env::{Action, Env, EnvConfig, JointVelocityAction, Physics};

fn hold() -> Action {
    Action::JointVelocity(JointVelocityAction { gripper: 1.0, ..Default::default() })
}

fn stepping(c: &mut Criterion) {
    let config = EnvConfig { render: false, max_episode_steps: usize::MAX, ..EnvConfig::default() };
    let mut env = Env::new(config.clone()).unwrap();
    env.reset(0).unwrap();
    let source = config.model_source();
    let mut bare = Physics::new(source.load().unwrap(), &source.display_name()).unwrap();
    bare.restore(&env.physics().snapshot()).unwrap();
    let substeps = env.physics_steps_per_env_step();
    let action = hold();
    let mut group = c.benchmark_group("step");
    group.bench_function("env_step_no_render", |b| b.iter(|| env.step(&action).unwrap()));
    group.bench_function(format!("bare_mj_step_x{substeps}"), |b| b.iter(|| bare.step(substeps)));
    group.finish();
}

fn rendering(c: &mut Criterion) {
    let mut env = Env::new(EnvConfig::default()).unwrap();
    env.reset(0).unwrap();
    c.bench_function("render_three_cameras_128px_fast", |b| b.iter(|| env.render().unwrap()));
}

criterion_group!(benches, stepping, rendering);
criterion_main!(benches);
