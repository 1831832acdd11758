//! The analytic DARKO kinematics of the controllers crate agree with MuJoCo's model of the
//! robot: TCP pose and `mj_jacSite` over 1,000 random configurations, to 1e-9.

use m4d_controllers::kinematics::{ARM_START, DOF, DarkoKinematics, JointVector, Kinematics};
use m4d_controllers::panda;
use m4d_env::{ModelSource, Physics, SceneId};
use rand::{Rng, SeedableRng};

#[test]
fn analytic_pose_and_jacobian_match_mujoco() {
    let source = ModelSource::Embedded(SceneId::TwoTable);
    let mut physics = Physics::new(source.load().unwrap(), "two_table").unwrap();
    let model = DarkoKinematics::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let robot = physics.robot().clone();
    let dofs = robot.whole_body_dofs();
    let (mut worst_pose, mut worst_jacobian) = (0.0_f64, 0.0_f64);
    for _ in 0..1000 {
        let mut q = JointVector::zeros();
        q[0] = rng.random_range(-5.0..5.0);
        q[1] = rng.random_range(-5.0..5.0);
        q[2] = rng.random_range(-3.1..3.1);
        for i in 0..7 {
            q[ARM_START + i] = rng.random_range(panda::Q_MIN[i]..panda::Q_MAX[i]);
        }
        physics.set_base_pose([q[0], q[1], q[2]]);
        physics.set_arm_qpos(std::array::from_fn(|i| q[ARM_START + i]));
        physics.forward();
        let mujoco = physics.ee_pose().to_isometry();
        let analytic = model.state(&q);
        worst_pose = worst_pose
            .max((mujoco.translation.vector - analytic.ee.translation.vector).amax())
            .max(mujoco.rotation.angle_to(&analytic.ee.rotation));
        let (jacp, jacr) = physics.data().jac_site(true, true, robot.ee_site);
        let nv = physics.model().ffi().nv as usize;
        for (k, &dof) in dofs.iter().enumerate().take(DOF) {
            for row in 0..3 {
                worst_jacobian = worst_jacobian
                    .max((jacp[row * nv + dof] - analytic.jacobian[(row, k)]).abs())
                    .max((jacr[row * nv + dof] - analytic.jacobian[(3 + row, k)]).abs());
            }
        }
    }
    eprintln!("1,000 configurations: pose error {worst_pose:e}, Jacobian error {worst_jacobian:e}");
    assert!(worst_pose < 1e-9, "pose error {worst_pose:e}");
    assert!(worst_jacobian < 1e-9, "Jacobian error {worst_jacobian:e}");
}
