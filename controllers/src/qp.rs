//! Dense quadratic programs and the solver interface.
//!
//! `min 1/2 x^T H x + c^T x  s.t.  A_eq x = b_eq,  A_in x <= b_in,  lower <= x <= upper`.

use crate::error::ControllerError;
use nalgebra::{DMatrix, DVector};

/// A dense QP; bounds may be infinite.
#[derive(Debug, Clone, PartialEq)]
pub struct QpProblem {
    /// Symmetric positive (semi-)definite Hessian, n x n.
    pub hessian: DMatrix<f64>,
    /// Linear term, n.
    pub linear: DVector<f64>,
    /// Equality constraint matrix, m_eq x n.
    pub eq_matrix: DMatrix<f64>,
    /// Equality right-hand side, m_eq.
    pub eq_rhs: DVector<f64>,
    /// Inequality constraint matrix, m_in x n.
    pub ineq_matrix: DMatrix<f64>,
    /// Inequality right-hand side, m_in.
    pub ineq_rhs: DVector<f64>,
    /// Lower bounds, n (may be -inf).
    pub lower: DVector<f64>,
    /// Upper bounds, n (may be +inf).
    pub upper: DVector<f64>,
}

impl QpProblem {
    /// A problem with `n` variables and no constraints.
    pub fn unconstrained(hessian: DMatrix<f64>, linear: DVector<f64>) -> Self {
        let n = linear.len();
        Self {
            hessian,
            linear,
            eq_matrix: DMatrix::zeros(0, n),
            eq_rhs: DVector::zeros(0),
            ineq_matrix: DMatrix::zeros(0, n),
            ineq_rhs: DVector::zeros(0),
            lower: DVector::from_element(n, f64::NEG_INFINITY),
            upper: DVector::from_element(n, f64::INFINITY),
        }
    }

    /// Number of variables.
    pub fn dim(&self) -> usize {
        self.linear.len()
    }

    /// The objective at `x`.
    pub fn objective(&self, x: &DVector<f64>) -> f64 {
        0.5 * x.dot(&(&self.hessian * x)) + self.linear.dot(x)
    }

    /// The largest violation of any constraint at `x` (0 when feasible).
    pub fn max_violation(&self, x: &DVector<f64>) -> f64 {
        let eq = (&self.eq_matrix * x - &self.eq_rhs).amax();
        let ineq = (&self.ineq_matrix * x - &self.ineq_rhs).iter().fold(0.0_f64, |m, &v| m.max(v));
        let bounds = (0..self.dim()).fold(0.0_f64, |m, i| m.max(self.lower[i] - x[i]).max(x[i] - self.upper[i]));
        eq.max(ineq).max(bounds)
    }

    /// Checks shapes and values; the message names the first problem.
    pub fn validate(&self) -> Result<(), ControllerError> {
        let n = self.dim();
        let shapes = [
            ("hessian", self.hessian.shape(), (n, n)),
            ("eq_matrix", self.eq_matrix.shape(), (self.eq_rhs.len(), n)),
            ("ineq_matrix", self.ineq_matrix.shape(), (self.ineq_rhs.len(), n)),
            ("lower", (self.lower.len(), 1), (n, 1)),
            ("upper", (self.upper.len(), 1), (n, 1)),
        ];
        for (name, got, expected) in shapes {
            if got != expected {
                return Err(ControllerError::InvalidProblem {
                    part: name.into(),
                    problem: format!("is {}x{}, expected {}x{}", got.0, got.1, expected.0, expected.1),
                });
            }
        }
        let finite = |name: &str, values: &[f64]| match values.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(ControllerError::InvalidProblem {
                part: format!("{name}[{i}]"),
                problem: format!("is {}, expected a finite number", values[i]),
            }),
            None => Ok(()),
        };
        finite("hessian", self.hessian.as_slice())?;
        finite("linear", self.linear.as_slice())?;
        finite("eq_matrix", self.eq_matrix.as_slice())?;
        finite("eq_rhs", self.eq_rhs.as_slice())?;
        finite("ineq_matrix", self.ineq_matrix.as_slice())?;
        finite("ineq_rhs", self.ineq_rhs.as_slice())?;
        if let Some(i) =
            (0..n).find(|&i| self.lower[i].is_nan() || self.upper[i].is_nan() || self.lower[i] > self.upper[i])
        {
            return Err(ControllerError::InvalidProblem {
                part: format!("bounds of x[{i}]"),
                problem: format!("are [{}, {}], expected lower <= upper", self.lower[i], self.upper[i]),
            });
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    /// An optimal solution was found.
    Solved,
    /// The constraints cannot all hold.
    Infeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// The problem is malformed or numerically unusable (e.g. an indefinite Hessian).
    NumericalError(String),
}

impl SolveStatus {
    /// Whether `x` is an optimal solution.
    pub fn is_solved(&self) -> bool {
        matches!(self, SolveStatus::Solved)
    }
}

/// The result of a solve: `x` is meaningful only when the status is `Solved`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// How the solve ended.
    pub status: SolveStatus,
    /// The minimiser (zeros when not solved).
    pub x: DVector<f64>,
    /// Iterations the solver took.
    pub iterations: usize,
}

impl QpSolution {
    /// A failed solve of an `n`-variable problem.
    pub fn failed(status: SolveStatus, n: usize, iterations: usize) -> Self {
        Self { status, x: DVector::zeros(n), iterations }
    }
}

/// A QP solver. Failures are statuses, never panics.
pub trait QpSolver {
    /// The solver's name, for reports.
    fn name(&self) -> &'static str;
    /// Solves `problem`.
    fn solve(&mut self, problem: &QpProblem) -> QpSolution;
}
