//! QP solvers behind the [`crate::QpSolver`] trait, and the choice between them.

mod active_set;
mod clarabel_solver;

pub use active_set::ActiveSetSolver;
pub use clarabel_solver::ClarabelSolver;

use crate::qp::QpSolver;

/// Which solver a controller uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// The dense Goldfarb-Idnani dual active-set method (the fast path).
    #[default]
    ActiveSet,
    /// Clarabel's interior-point method (the reference).
    Clarabel,
}

impl SolverKind {
    /// A new solver of this kind.
    pub fn build(self) -> Box<dyn QpSolver + Send> {
        match self {
            SolverKind::ActiveSet => Box::new(ActiveSetSolver::default()),
            SolverKind::Clarabel => Box::new(ClarabelSolver::default()),
        }
    }
}
