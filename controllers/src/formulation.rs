//! The two QP formulations of the whole-body controller (the paper's eq. 10 and 11-12).
//!
//! Holistic: variables `[qdot; delta]`, `min 1/2 qdot^T Q qdot + 1/2 w delta^T delta + c^T qdot`
//! with `J qdot + delta = nu*` and bounded slack. Reduced: the slack substituted,
//! `Q_red = Q + w J^T J`, `c_red = c - w J^T nu*`, over `qdot` alone. With the same weights and
//! unbounded slack both have the same minimiser.

use nalgebra::{DMatrix, DVector};

use crate::constraints::VelocityConstraints;
use crate::kinematics::{DOF, Jacobian, JointVector, Twist};
use crate::qp::QpProblem;

/// Which formulation to build.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Formulation {
    /// Slack variables on the task; `slack_bound` limits each slack component (None: unbounded).
    Holistic {
        /// Bound on each slack component (Haviland: 10).
        slack_bound: Option<f64>,
    },
    /// Slack eliminated by substitution.
    Reduced,
}

/// The cost terms shared by both formulations.
#[derive(Debug, Clone, PartialEq)]
pub struct CostTerms {
    /// Diagonal of the velocity regularisation `Q` (base x, y, yaw, arm joints).
    pub velocity_weights: JointVector,
    /// Weight `w` of the task error `|nu* - J qdot|^2` (the slack weight of the holistic form).
    pub task_weight: f64,
    /// Linear preference term `c_q` (manipulability, heading, ICN).
    pub linear: JointVector,
}

impl Formulation {
    /// Number of decision variables.
    pub fn dim(&self) -> usize {
        match self {
            Formulation::Holistic { .. } => DOF + 6,
            Formulation::Reduced => DOF,
        }
    }

    /// The QP for task `twist` with Jacobian `jacobian` under `constraints`.
    pub fn build(
        &self,
        jacobian: &Jacobian,
        twist: &Twist,
        cost: &CostTerms,
        constraints: &VelocityConstraints,
    ) -> QpProblem {
        let j = DMatrix::from_column_slice(6, DOF, jacobian.as_slice());
        let nu = DVector::from_column_slice(twist.as_slice());
        let q_diag = DMatrix::from_diagonal(&DVector::from_column_slice(cost.velocity_weights.as_slice()));
        let c_q = DVector::from_column_slice(cost.linear.as_slice());
        match self {
            Formulation::Reduced => {
                let w = cost.task_weight;
                let hessian = q_diag + (j.transpose() * &j) * w;
                let linear = c_q - j.transpose() * &nu * w;
                QpProblem {
                    hessian,
                    linear,
                    eq_matrix: DMatrix::zeros(0, DOF),
                    eq_rhs: DVector::zeros(0),
                    ineq_matrix: constraints.matrix.clone(),
                    ineq_rhs: constraints.rhs.clone(),
                    lower: constraints.lower.clone(),
                    upper: constraints.upper.clone(),
                }
            }
            Formulation::Holistic { slack_bound } => {
                let n = DOF + 6;
                let mut hessian = DMatrix::zeros(n, n);
                hessian.view_mut((0, 0), (DOF, DOF)).copy_from(&q_diag);
                hessian.view_mut((DOF, DOF), (6, 6)).fill_diagonal(cost.task_weight);
                let mut linear = DVector::zeros(n);
                linear.rows_mut(0, DOF).copy_from(&c_q);
                let mut eq_matrix = DMatrix::zeros(6, n);
                eq_matrix.view_mut((0, 0), (6, DOF)).copy_from(&j);
                eq_matrix.view_mut((0, DOF), (6, 6)).fill_diagonal(1.0);
                let mut ineq_matrix = DMatrix::zeros(constraints.matrix.nrows(), n);
                ineq_matrix.view_mut((0, 0), (constraints.matrix.nrows(), DOF)).copy_from(&constraints.matrix);
                let bound = slack_bound.unwrap_or(f64::INFINITY);
                let mut lower = DVector::from_element(n, -bound);
                let mut upper = DVector::from_element(n, bound);
                lower.rows_mut(0, DOF).copy_from(&constraints.lower);
                upper.rows_mut(0, DOF).copy_from(&constraints.upper);
                QpProblem {
                    hessian,
                    linear,
                    eq_matrix,
                    eq_rhs: nu,
                    ineq_matrix,
                    ineq_rhs: constraints.rhs.clone(),
                    lower,
                    upper,
                }
            }
        }
    }
}
