//! The formulations and solvers agree where theory says they must, and every command they
//! return satisfies the constraints.

use m4d_controllers::constraints::{self, ConstraintConfig};
use m4d_controllers::controller::{ControllerConfig, Preset, WeightSchedule, WholeBodyController};
use m4d_controllers::formulation::{CostTerms, Formulation};
use m4d_controllers::kinematics::{ARM_START, DarkoKinematics, JointVector, Kinematics, Twist};
use m4d_controllers::solvers::{ActiveSetSolver, ClarabelSolver};
use m4d_controllers::{QpSolver, panda};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_q(rng: &mut ChaCha8Rng) -> JointVector {
    let mut q = JointVector::zeros();
    q[0] = rng.random_range(-2.0..2.0);
    q[1] = rng.random_range(-2.0..2.0);
    q[2] = rng.random_range(-3.0..3.0);
    for i in 0..7 {
        // mostly inside the limits, sometimes within the dampers' reach
        q[ARM_START + i] = rng.random_range(panda::Q_MIN[i] + 0.02..panda::Q_MAX[i] - 0.02);
    }
    q
}

fn random_twist(rng: &mut ChaCha8Rng, scale: f64) -> Twist {
    Twist::from_fn(|_, _| rng.random_range(-scale..scale))
}

fn random_cost(rng: &mut ChaCha8Rng) -> CostTerms {
    let mut velocity_weights = JointVector::from_element(rng.random_range(0.005..0.05));
    velocity_weights.fixed_rows_mut::<3>(0).fill(rng.random_range(0.1..5.0));
    CostTerms {
        velocity_weights,
        task_weight: rng.random_range(0.3..20.0),
        linear: JointVector::from_fn(|_, _| rng.random_range(-0.05..0.05)),
    }
}

#[test]
fn slack_and_reduced_forms_agree_with_unbounded_slack() {
    let model = DarkoKinematics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut solver = ActiveSetSolver::default();
    for trial in 0..1000 {
        let q = random_q(&mut rng);
        let jacobian = model.jacobian(&q);
        let twist = random_twist(&mut rng, 0.6);
        let cost = random_cost(&mut rng);
        let limits = constraints::build(&ConstraintConfig::default(), &q, &[]);
        let holistic = Formulation::Holistic { slack_bound: None }.build(&jacobian, &twist, &cost, &limits);
        let reduced = Formulation::Reduced.build(&jacobian, &twist, &cost, &limits);
        let a = solver.solve(&holistic);
        let b = solver.solve(&reduced);
        assert!(a.status.is_solved() && b.status.is_solved(), "trial {trial}: {:?} {:?}", a.status, b.status);
        let difference = (a.x.rows(0, 10) - &b.x).amax();
        assert!(difference < 1e-6, "trial {trial}: qdot differs by {difference:e}");
    }
}

#[test]
fn the_active_set_solver_agrees_with_clarabel_on_ten_thousand_problems() {
    let model = DarkoKinematics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut fast, mut reference) = (ActiveSetSolver::default(), ClarabelSolver::default());
    let mut worst: f64 = 0.0;
    let mut infeasible = 0;
    let mut worst_gap: f64 = 0.0;
    for trial in 0..10_000 {
        let q = random_q(&mut rng);
        let jacobian = model.jacobian(&q);
        let twist = random_twist(&mut rng, 1.5);
        let cost = random_cost(&mut rng);
        let limits = constraints::build(&ConstraintConfig::default(), &q, &[]);
        let formulation = if trial % 2 == 0 {
            Formulation::Reduced
        } else {
            Formulation::Holistic { slack_bound: Some(rng.random_range(0.05..1.0)) }
        };
        let problem = formulation.build(&jacobian, &twist, &cost, &limits);
        let (a, b) = (fast.solve(&problem), reference.solve(&problem));
        assert_eq!(a.status, b.status, "trial {trial}: the solvers disagree on the outcome");
        if !a.status.is_solved() {
            infeasible += 1;
            continue;
        }
        assert!(
            problem.max_violation(&a.x) < 1e-9,
            "trial {trial}: active set violates by {:e}",
            problem.max_violation(&a.x)
        );
        let (fa, fb) = (problem.objective(&a.x), problem.objective(&b.x));
        let tolerance = 1e-7 * (1.0 + fb.abs());
        assert!(fa <= fb + tolerance, "trial {trial}: objective {fa} above Clarabel's {fb}");
        // strong convexity: f(b) - f(a) >= 1/2 (b - a)^T H (b - a) when a is the minimiser, so
        // Clarabel's point lies where its objective gap allows and nowhere else
        let d = &b.x - &a.x;
        let h_distance = 0.5 * d.dot(&(&problem.hessian * &d));
        assert!(
            h_distance <= (fb - fa) + tolerance,
            "trial {trial}: Clarabel's point is {h_distance:e} away in the Hessian norm, gap {:e}",
            fb - fa
        );
        worst = worst.max(d.amax());
        worst_gap = worst_gap.max((fb - fa).abs() / (1.0 + fb.abs()));
    }
    eprintln!(
        "10,000 problems: {infeasible} infeasible for both; largest relative objective gap {worst_gap:e}, largest coordinate difference {worst:e}"
    );
    assert!(infeasible < 2_000, "{infeasible} infeasible problems: the sample is too tight");
    assert!(worst_gap < 1e-7, "largest relative objective gap to Clarabel: {worst_gap:e}");
}

fn goal_ahead(model: &DarkoKinematics, q: &JointVector, offset: Vector3<f64>) -> Isometry3<f64> {
    let ee = model.forward(q);
    Isometry3::from_parts(
        Translation3::from(ee.translation.vector + offset),
        ee.rotation * UnitQuaternion::from_euler_angles(0.0, 0.3, 0.4),
    )
}

#[test]
fn every_command_of_every_preset_satisfies_the_constraints() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for preset in Preset::PAPER {
        let mut controller = WholeBodyController::from_preset(preset);
        for trial in 0..300 {
            let q = random_q(&mut rng);
            let offset =
                Vector3::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), rng.random_range(-0.3..0.3));
            let goal = goal_ahead(controller.kinematics(), &q, offset);
            let out = controller.tick_to_goal(&q, &goal, &[]);
            assert!(out.status.is_solved(), "{preset:?} trial {trial}: {:?}", out.status);
            let limits = constraints::build(&controller.config().constraints, &q, &[]);
            assert!(limits.satisfied_by(&out.qdot, 1e-7), "{preset:?} trial {trial}: {:?}", out.qdot);
        }
    }
}

#[test]
fn an_infeasible_problem_yields_the_safe_command_and_a_status() {
    use m4d_controllers::constraints::CollisionPoint;
    let mut controller = WholeBodyController::from_preset(Preset::RemQp);
    let q = m4d_controllers::kinematics::ready_configuration();
    // a point already in contact that no motion can move: the damper demands an impossible retreat
    let stuck = CollisionPoint { normal: Vector3::x(), distance: 0.0, jacobian: nalgebra::SMatrix::zeros() };
    let goal = goal_ahead(controller.kinematics(), &q, Vector3::new(0.3, 0.0, 0.0));
    let out = controller.tick_to_goal(&q, &goal, &[stuck]);
    assert_eq!(out.status, m4d_controllers::SolveStatus::Infeasible);
    assert_eq!(out.qdot, JointVector::zeros());
    assert_eq!(controller.stats().failures, 1);
    let mut clarabel = WholeBodyController::new(ControllerConfig {
        solver: m4d_controllers::solvers::SolverKind::Clarabel,
        ..ControllerConfig::preset(Preset::Baseline)
    })
    .unwrap();
    let stuck = CollisionPoint { normal: Vector3::x(), distance: 0.0, jacobian: nalgebra::SMatrix::zeros() };
    let out = clarabel.tick_to_goal(&q, &goal, &[stuck]);
    assert!(!out.status.is_solved() && out.qdot == JointVector::zeros(), "{:?}", out.status);
}

#[test]
fn invalid_configs_name_the_field() {
    let config =
        ControllerConfig { task_weight: WeightSchedule::Constant { value: -1.0 }, ..ControllerConfig::default() };
    assert!(WholeBodyController::new(config).unwrap_err().to_string().contains("task_weight"));
    let mut config = ControllerConfig::default();
    config.servo.max_linear = 0.0;
    assert!(WholeBodyController::new(config).unwrap_err().to_string().contains("servo.max_linear"));
    assert!(Preset::parse("fast").unwrap_err().to_string().contains("baseline, elim-slacks, baseline-icn, rem-qp"));
}
