//! Criterion benchmarks of the whole-body QP: one build + solve of the reduced problem (ReM-QP)
//! with the active-set solver and with Clarabel, the slack formulation with both, and a full
//! control tick (kinematics, ICN gradient, servo, constraints, acceleration bounds, solve).
#![allow(missing_docs)] // criterion's macros generate undocumented functions

use criterion::{Criterion, criterion_group, criterion_main};
use m4d_controllers::QpSolver;
use m4d_controllers::benchmark::{reference_case, tick_cases};
use m4d_controllers::constraints::{self, ConstraintConfig};
use m4d_controllers::controller::{Preset, WholeBodyController};
use m4d_controllers::formulation::Formulation;
use m4d_controllers::kinematics::Kinematics;
use m4d_controllers::solvers::{ActiveSetSolver, ClarabelSolver};

fn solves(c: &mut Criterion) {
    let (q, goal) = reference_case();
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
    let (q, goal) = reference_case();
    let mut group = c.benchmark_group("control_tick");
    for (name, config) in tick_cases() {
        let mut controller = WholeBodyController::new(config).expect("benchmark configs are valid");
        group.bench_function(name.replace([' ', ','], "_"), |b| b.iter(|| controller.tick_to_goal(&q, &goal, &[])));
    }
    group.finish();
}

criterion_group!(benches, solves, ticks);
criterion_main!(benches);
