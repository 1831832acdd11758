//! Clarabel's interior-point solver on the dense QP: the reference solver.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

use crate::qp::{QpProblem, QpSolution, QpSolver, SolveStatus};

/// Clarabel with default tolerances, silent.
#[derive(Debug, Clone)]
pub struct ClarabelSolver {
    /// Iteration limit. Default 200.
    pub max_iterations: u32,
}

impl Default for ClarabelSolver {
    fn default() -> Self {
        Self { max_iterations: 200 }
    }
}

/// Column-compressed copy of a dense matrix; `upper_only` keeps the upper triangle (for P).
fn to_csc(matrix: &DMatrix<f64>, upper_only: bool) -> CscMatrix<f64> {
    let (rows, cols) = matrix.shape();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for j in 0..cols {
        for i in 0..rows {
            let v = matrix[(i, j)];
            if v != 0.0 && (!upper_only || i <= j) {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

impl QpSolver for ClarabelSolver {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn solve(&mut self, problem: &QpProblem) -> QpSolution {
        let n = problem.dim();
        if let Err(error) = problem.validate() {
            return QpSolution::failed(SolveStatus::NumericalError(error.to_string()), n, 0);
        }
        // stack: equalities (zero cone), then inequalities and finite bounds (nonnegative cone)
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for i in 0..problem.eq_rhs.len() {
            rows.push((problem.eq_matrix.row(i).iter().copied().collect(), problem.eq_rhs[i]));
        }
        let n_eq = rows.len();
        for i in 0..problem.ineq_rhs.len() {
            rows.push((problem.ineq_matrix.row(i).iter().copied().collect(), problem.ineq_rhs[i]));
        }
        for k in 0..n {
            let unit = |sign: f64| (0..n).map(|j| if j == k { sign } else { 0.0 }).collect::<Vec<_>>();
            if problem.upper[k].is_finite() {
                rows.push((unit(1.0), problem.upper[k]));
            }
            if problem.lower[k].is_finite() {
                rows.push((unit(-1.0), -problem.lower[k]));
            }
        }
        let a = DMatrix::from_fn(rows.len(), n, |i, j| rows[i].0[j]);
        let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let mut cones = Vec::new();
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if rows.len() > n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(rows.len() - n_eq));
        }
        let settings = match DefaultSettingsBuilder::default().verbose(false).max_iter(self.max_iterations).build() {
            Ok(s) => s,
            Err(e) => return QpSolution::failed(SolveStatus::NumericalError(e.to_string()), n, 0),
        };
        let p = to_csc(&problem.hessian, true);
        let mut solver =
            match DefaultSolver::new(&p, problem.linear.as_slice(), &to_csc(&a, false), &b, &cones, settings) {
                Ok(s) => s,
                Err(e) => return QpSolution::failed(SolveStatus::NumericalError(e.to_string()), n, 0),
            };
        solver.solve();
        let iterations = solver.info.iterations as usize;
        let status = match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => SolveStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => SolveStatus::Infeasible,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => SolveStatus::MaxIterations,
            other => SolveStatus::NumericalError(format!("clarabel: {other:?}")),
        };
        if status.is_solved() {
            QpSolution { status, x: DVector::from_column_slice(&solver.solution.x), iterations }
        } else {
            QpSolution::failed(status, n, iterations)
        }
    }
}
