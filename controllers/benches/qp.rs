//! Criterion benchmarks of the whole-body QP: one build + solve of the reduced problem (ReM-QP)
//! with the active-set solver and with Clarabel, the slack formulation with both, and a full
//! control tick (kinematics, ICN gradient, servo, constraints, solve).

use criterion::{Criterion, criterion_group, criterion_main};
use m4d_controllers::constraints::{self, ConstraintConfig};
use m4d_controllers::controller::{ControllerConfig, IcnGradient, IcnPreference, Preset, WholeBodyController};
use m4d_controllers::formulation::Formulation;
use m4d_controllers::kinematics::{ARM_START, JointVector, Kinematics};
use m4d_controllers::solvers::{ActiveSetSolver, ClarabelSolver};
use m4d_controllers::{QpSolver, panda};
use nalgebra::{Isometry3, Translation3, Vector3};

fn configuration() -> (JointVector, Isometry3<f64>) {
    let mut q = JointVector::zeros();
    q[2] = 0.3;
    for i in 0..7 {
        q[ARM_START + i] = panda::READY[i] + 0.1 * (i as f64).sin();
    }
    let controller = WholeBodyController::from_preset(Preset::RemQp);
    let ee = controller.kinematics().forward(&q);
    let goal =
        Isometry3::from_parts(Translation3::from(ee.translation.vector + Vector3::new(0.8, 0.3, -0.2)), ee.rotation);
    (q, goal)
}

fn solves(c: &mut Criterion) {
    let (q, goal) = configuration();
    let controller = WholeBodyController::from_preset(Preset::RemQp);
    let state = controller.kinematics().state(&q);
    let servo = controller.config().servo.servo(&state.ee, &goal);
    let cost = controller.cost_terms(&q, &state, servo.spatial_error);
    let limits = constraints::build(&ConstraintConfig::default(), &q, &[]);
    let mut group = c.benchmark_group("qp_build_and_solve");
    for (name, formulation) in
        [("reduced", Formulation::Reduced), ("slack", Formulation::Holistic { slack_bound: Some(10.0) })]
    {
        let mut active_set = ActiveSetSolver::default();
        group.bench_function(format!("{name}_active_set"), |b| {
            b.iter(|| active_set.solve(&formulation.build(&state.jacobian, &servo.twist, &cost, &limits)))
        });
        let mut clarabel = ClarabelSolver::default();
        group.bench_function(format!("{name}_clarabel"), |b| {
            b.iter(|| clarabel.solve(&formulation.build(&state.jacobian, &servo.twist, &cost, &limits)))
        });
    }
    group.finish();
}

fn ticks(c: &mut Criterion) {
    let (q, goal) = configuration();
    let mut group = c.benchmark_group("control_tick");
    for preset in Preset::ALL {
        let mut controller = WholeBodyController::from_preset(preset);
        group.bench_function(preset.name(), |b| b.iter(|| controller.tick_to_goal(&q, &goal, &[])));
    }
    let analytic = ControllerConfig {
        icn: Some(IcnPreference { gain: 1.0, gradient: IcnGradient::Analytic }),
        ..ControllerConfig::preset(Preset::RemQp)
    };
    let mut controller = WholeBodyController::new(analytic).unwrap();
    group.bench_function("rem-qp_analytic_icn", |b| b.iter(|| controller.tick_to_goal(&q, &goal, &[])));
    group.finish();
}

criterion_group!(benches, solves, ticks);
criterion_main!(benches);
