//! A dense dual active-set QP solver (Goldfarb and Idnani, 1983) for strictly convex problems.
//!
//! Written here because no permissively licensed Rust crate offers a small dense active-set
//! solver (the `quadprog` crate is GPL). The method starts from the unconstrained minimum and
//! adds the most violated constraint one at a time, dropping constraints whose multipliers
//! would turn negative, so it needs no feasible starting point and finishes in a handful of
//! iterations on the whole-body problems (10 to 16 variables, about 30 constraints).
//!
//! Internally every constraint reads `n^T x >= b`; equalities are added first and never dropped.
//! `J = L^-T Q` and the upper-triangular `R` are kept updated by Givens rotations, where
//! `H = L L^T` and `L^-1 N = Q [R; 0]` for the matrix `N` of active normals.

use nalgebra::{DMatrix, DVector};

use crate::qp::{QpProblem, QpSolution, QpSolver, SolveStatus};

/// The Goldfarb-Idnani dual active-set method.
#[derive(Debug, Clone)]
pub struct ActiveSetSolver {
    /// Iteration limit (constraint additions and drops). Default 200.
    pub max_iterations: usize,
    /// Feasibility tolerance on constraint values. Default 1e-9.
    pub tolerance: f64,
}

impl Default for ActiveSetSolver {
    fn default() -> Self {
        Self { max_iterations: 200, tolerance: 1e-9 }
    }
}

/// The constraints in `n^T x >= b` form, one normal per row.
struct Constraints {
    normals: DMatrix<f64>,
    rhs: DVector<f64>,
    equalities: usize,
}

impl Constraints {
    fn of(problem: &QpProblem) -> Self {
        let n = problem.dim();
        let finite_upper: Vec<usize> = (0..n).filter(|&k| problem.upper[k].is_finite()).collect();
        let finite_lower: Vec<usize> = (0..n).filter(|&k| problem.lower[k].is_finite()).collect();
        let (m_eq, m_in) = (problem.eq_rhs.len(), problem.ineq_rhs.len());
        let m = m_eq + m_in + finite_upper.len() + finite_lower.len();
        let mut normals = DMatrix::zeros(m, n);
        let mut rhs = DVector::zeros(m);
        normals.rows_mut(0, m_eq).copy_from(&problem.eq_matrix);
        rhs.rows_mut(0, m_eq).copy_from(&problem.eq_rhs);
        normals.rows_mut(m_eq, m_in).copy_from(&(-&problem.ineq_matrix));
        rhs.rows_mut(m_eq, m_in).copy_from(&(-&problem.ineq_rhs));
        let mut row = m_eq + m_in;
        for &k in &finite_upper {
            normals[(row, k)] = -1.0;
            rhs[row] = -problem.upper[k];
            row += 1;
        }
        for &k in &finite_lower {
            normals[(row, k)] = 1.0;
            rhs[row] = problem.lower[k];
            row += 1;
        }
        Self { normals, rhs, equalities: m_eq }
    }

    fn normal(&self, i: usize) -> DVector<f64> {
        self.normals.row(i).transpose()
    }

    fn slack(&self, i: usize, x: &DVector<f64>) -> f64 {
        self.normals.row(i).dot(&x.transpose()) - self.rhs[i]
    }
}

/// The factorisation state of the active set.
struct ActiveSet {
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    indices: Vec<usize>,
    multipliers: Vec<f64>,
}

/// The rotation (c, s) with `[c s; -s c] [a; b] = [h; 0]`.
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = a.hypot(b);
    if h == 0.0 { (1.0, 0.0, 0.0) } else { (a / h, b / h, h) }
}

impl ActiveSet {
    fn size(&self) -> usize {
        self.indices.len()
    }

    /// Primal direction `z = J2 J2^T n` and dual direction `r = R^-1 J1^T n`.
    fn directions(&self, normal: &DVector<f64>) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
        let q = self.size();
        let n = self.j.nrows();
        let d = self.j.transpose() * normal;
        let mut z = DVector::zeros(n);
        for col in q..n {
            z.axpy(d[col], &self.j.column(col), 1.0);
        }
        let mut r = DVector::zeros(q);
        for i in (0..q).rev() {
            let mut sum = d[i];
            for k in i + 1..q {
                sum -= self.r[(i, k)] * r[k];
            }
            r[i] = sum / self.r[(i, i)];
        }
        (z, r, d)
    }

    /// Adds constraint `index` with normal image `d = J^T n`; false if it is linearly dependent
    /// on the active ones.
    fn add(&mut self, index: usize, mut d: DVector<f64>, multiplier: f64) -> bool {
        let q = self.size();
        let n = self.j.nrows();
        for col in (q + 1..n).rev() {
            let (c, s, h) = givens(d[col - 1], d[col]);
            if s == 0.0 {
                continue;
            }
            d[col - 1] = h;
            d[col] = 0.0;
            for row in 0..n {
                let (a, b) = (self.j[(row, col - 1)], self.j[(row, col)]);
                self.j[(row, col - 1)] = c * a + s * b;
                self.j[(row, col)] = -s * a + c * b;
            }
        }
        let scale = d.rows(0, q + 1).amax().max(1.0);
        if q >= n || d[q].abs() <= 1e-12 * scale {
            return false;
        }
        for row in 0..=q {
            self.r[(row, q)] = d[row];
        }
        self.indices.push(index);
        self.multipliers.push(multiplier);
        true
    }

    /// Drops the active constraint at position `k` and restores the triangular factor.
    fn drop(&mut self, k: usize) {
        let q = self.size();
        let n = self.j.nrows();
        for col in k..q - 1 {
            for row in 0..q {
                self.r[(row, col)] = self.r[(row, col + 1)];
            }
        }
        for row in 0..q {
            self.r[(row, q - 1)] = 0.0;
        }
        for i in k..q - 1 {
            let (c, s, h) = givens(self.r[(i, i)], self.r[(i + 1, i)]);
            self.r[(i, i)] = h;
            self.r[(i + 1, i)] = 0.0;
            for col in i + 1..q - 1 {
                let (a, b) = (self.r[(i, col)], self.r[(i + 1, col)]);
                self.r[(i, col)] = c * a + s * b;
                self.r[(i + 1, col)] = -s * a + c * b;
            }
            for row in 0..n {
                let (a, b) = (self.j[(row, i)], self.j[(row, i + 1)]);
                self.j[(row, i)] = c * a + s * b;
                self.j[(row, i + 1)] = -s * a + c * b;
            }
        }
        self.indices.remove(k);
        self.multipliers.remove(k);
    }
}

impl QpSolver for ActiveSetSolver {
    fn name(&self) -> &'static str {
        "active_set"
    }

    fn solve(&mut self, problem: &QpProblem) -> QpSolution {
        let n = problem.dim();
        if let Err(error) = problem.validate() {
            return QpSolution::failed(SolveStatus::NumericalError(error.to_string()), n, 0);
        }
        let Some(cholesky) = problem.hessian.clone().cholesky() else {
            return QpSolution::failed(
                SolveStatus::NumericalError("the Hessian is not positive definite".into()),
                n,
                0,
            );
        };
        let l_inverse = match cholesky.l().solve_lower_triangular(&DMatrix::identity(n, n)) {
            Some(inverse) => inverse,
            None => return QpSolution::failed(SolveStatus::NumericalError("singular Cholesky factor".into()), n, 0),
        };
        let constraints = Constraints::of(problem);
        let mut active = ActiveSet {
            j: l_inverse.transpose(),
            r: DMatrix::zeros(n, n),
            indices: Vec::new(),
            multipliers: Vec::new(),
        };
        let mut x = -cholesky.solve(&problem.linear);
        let mut iterations = 0;

        // equalities first: each is met exactly by a full step and never dropped
        for i in 0..constraints.equalities {
            let normal = constraints.normal(i);
            let (z, r, d) = active.directions(&normal);
            let curvature = z.dot(&normal);
            if curvature.abs() <= 1e-14 {
                return QpSolution::failed(SolveStatus::Infeasible, n, iterations);
            }
            let t = -constraints.slack(i, &x) / curvature;
            x.axpy(t, &z, 1.0);
            for (u, ri) in active.multipliers.iter_mut().zip(r.iter()) {
                *u -= t * ri;
            }
            if !active.add(i, d, t) {
                return QpSolution::failed(SolveStatus::Infeasible, n, iterations);
            }
            iterations += 1;
        }

        loop {
            // the most violated inactive inequality
            let mut worst: Option<(usize, f64)> = None;
            for i in constraints.equalities..constraints.rhs.len() {
                if active.indices.contains(&i) {
                    continue;
                }
                let s = constraints.slack(i, &x);
                let scale = 1.0 + constraints.rhs[i].abs();
                if s < -self.tolerance * scale && worst.is_none_or(|(_, w)| s < w) {
                    worst = Some((i, s));
                }
            }
            let Some((p, _)) = worst else {
                return QpSolution { status: SolveStatus::Solved, x, iterations };
            };
            let normal = constraints.normal(p);
            let mut added_multiplier = 0.0;
            loop {
                iterations += 1;
                if iterations > self.max_iterations {
                    return QpSolution::failed(SolveStatus::MaxIterations, n, iterations);
                }
                let (z, r, d) = active.directions(&normal);
                // partial step: the first active inequality whose multiplier reaches zero
                let mut partial: Option<(usize, f64)> = None;
                for (k, (&index, &u)) in active.indices.iter().zip(&active.multipliers).enumerate() {
                    if index >= constraints.equalities && r[k] > 1e-14 {
                        let t = u / r[k];
                        if partial.is_none_or(|(_, best)| t < best) {
                            partial = Some((k, t));
                        }
                    }
                }
                // full step: the violated constraint becomes active
                let curvature = z.dot(&normal);
                let full =
                    (curvature > 1e-14 * normal.norm_squared().max(1.0)).then(|| -constraints.slack(p, &x) / curvature);
                let t = match (partial, full) {
                    (None, None) => return QpSolution::failed(SolveStatus::Infeasible, n, iterations),
                    (Some((_, tp)), None) => tp,
                    (None, Some(tf)) => tf,
                    (Some((_, tp)), Some(tf)) => tp.min(tf),
                };
                if full.is_some() {
                    x.axpy(t, &z, 1.0);
                }
                for (u, ri) in active.multipliers.iter_mut().zip(r.iter()) {
                    *u -= t * ri;
                }
                added_multiplier += t;
                if full.is_some_and(|tf| t >= tf) {
                    if !active.add(p, d, added_multiplier) {
                        return QpSolution::failed(
                            SolveStatus::NumericalError("degenerate constraint set".into()),
                            n,
                            iterations,
                        );
                    }
                    break;
                }
                let (k, _) = partial.expect("a partial step was taken");
                active.drop(k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_problem_with_a_known_answer() {
        // min (x-1)^2 + (y-2)^2 s.t. x + y <= 2, x >= 0: answer (0.5, 1.5)
        let mut problem = QpProblem::unconstrained(DMatrix::identity(2, 2) * 2.0, DVector::from_vec(vec![-2.0, -4.0]));
        problem.ineq_matrix = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        problem.ineq_rhs = DVector::from_vec(vec![2.0]);
        problem.lower[0] = 0.0;
        let solution = ActiveSetSolver::default().solve(&problem);
        assert_eq!(solution.status, SolveStatus::Solved);
        assert!((solution.x[0] - 0.5).abs() < 1e-12 && (solution.x[1] - 1.5).abs() < 1e-12, "{}", solution.x);
    }

    #[test]
    fn equalities_are_met() {
        let mut problem = QpProblem::unconstrained(DMatrix::identity(3, 3), DVector::zeros(3));
        problem.eq_matrix = DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 1.0]);
        problem.eq_rhs = DVector::from_vec(vec![3.0]);
        problem.upper[0] = 0.5;
        let solution = ActiveSetSolver::default().solve(&problem);
        assert!(solution.status.is_solved());
        assert!((&solution.x - DVector::from_vec(vec![0.5, 1.25, 1.25])).norm() < 1e-12, "{}", solution.x);
    }

    #[test]
    fn contradictory_constraints_are_infeasible() {
        let mut problem = QpProblem::unconstrained(DMatrix::identity(2, 2), DVector::zeros(2));
        problem.lower[0] = 1.0;
        problem.upper[0] = 2.0;
        problem.ineq_matrix = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        problem.ineq_rhs = DVector::from_vec(vec![0.0]);
        assert_eq!(ActiveSetSolver::default().solve(&problem).status, SolveStatus::Infeasible);
    }

    #[test]
    fn an_indefinite_hessian_is_a_status_not_a_panic() {
        let problem =
            QpProblem::unconstrained(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]), DVector::zeros(2));
        assert!(matches!(ActiveSetSolver::default().solve(&problem).status, SolveStatus::NumericalError(_)));
    }
}
