//! The fit's linear least-squares problem made small before Levenberg-Marquardt sees it.
//!
//! The Jacobian has a row per selected sample (tens of thousands) but a cycle's rows move
//! only a few unknowns: the free parameters, the valve delay and the cycle's own load and
//! start values. Each cycle's block [J_c | r_c] is reduced by its own Householder QR to an
//! upper triangle of a few rows (the rows R_c, Q_c^T r_c, and the length of the part of r_c
//! outside J_c's columns), and the stacked triangles S with the stacked v = [Q_c^T r_c ...;
//! rho] stand for the whole problem: S^T S = J^T J, S^T v = J^T r and |v| = |r| (every step
//! is orthogonal), which is all that MINPACK's Levenberg-Marquardt takes from J and r. The
//! cost is the blocks' QR, O(m w^2) with w the few columns of a cycle, instead of a pivoted
//! QR of the dense m x n Jacobian, O(m n^2).
//!
//! The LM crate takes the residuals of a trial point before it asks for the Jacobian there,
//! so the residual vector it is given must not depend on the Jacobian: it gets |r| e_1, and
//! the Jacobian H [S; 0] with the Householder reflection H that maps v to |v| e_1 (H is
//! orthogonal and symmetric, so the products above are unchanged).

use nalgebra::{DMatrix, DVector};

/// The Jacobian of one cycle's residuals in the unknowns that move it.
#[derive(Debug, Clone)]
pub(super) struct Block {
    /// The unknowns (columns of the whole Jacobian) of `values`' columns, increasing.
    pub(super) columns: Vec<usize>,
    /// d r_c / d theta_k, a row per residual of the cycle.
    pub(super) values: DMatrix<f64>,
}

/// Rows a block keeps after its reduction: its columns when it has more residuals than
/// that, else all its rows.
pub(super) fn reduced_rows(residuals: usize, columns: usize) -> usize {
    if residuals > columns {
        columns
    } else {
        residuals
    }
}

/// The stacked triangles S (a row per kept row, a column per unknown) and v = [Q^T r; rho]
/// of the module docs.
#[derive(Debug, Clone)]
pub(super) struct Reduced {
    pub(super) s: DMatrix<f64>,
    pub(super) v: DVector<f64>,
}

/// Reduces the cycles' `blocks` and `residuals` (same order) with `n` unknowns in all.
pub(super) fn reduce(blocks: &[Block], residuals: &[Vec<f64>], n: usize) -> Reduced {
    let k: usize = blocks
        .iter()
        .map(|b| reduced_rows(b.values.nrows(), b.columns.len()))
        .sum();
    let mut s = DMatrix::zeros(k, n);
    let mut v = DVector::zeros(k + 1);
    let mut outside = 0.0;
    let mut row = 0;
    for (b, r) in blocks.iter().zip(residuals) {
        let (m, w) = (b.values.nrows(), b.columns.len());
        if m > w {
            // QR of [J_c | r_c]: its R is [[R_c, Q_c^T r_c], [0, +-rho_c]].
            let aug =
                DMatrix::from_fn(m, w + 1, |i, j| if j < w { b.values[(i, j)] } else { r[i] });
            let tri = aug.qr().unpack_r();
            for i in 0..w {
                for (j, &col) in b.columns.iter().enumerate() {
                    s[(row + i, col)] = tri[(i, j)];
                }
                v[row + i] = tri[(i, w)];
            }
            outside += tri[(w, w)].powi(2);
            row += w;
        } else {
            for i in 0..m {
                for (j, &col) in b.columns.iter().enumerate() {
                    s[(row + i, col)] = b.values[(i, j)];
                }
                v[row + i] = r[i];
            }
            row += m;
        }
    }
    v[k] = outside.sqrt();
    Reduced { s, v }
}

impl Reduced {
    /// H [S; 0], H the Householder reflection with H v = |v| e_1 (the module docs).
    pub(super) fn rotated(&self) -> DMatrix<f64> {
        let (k, n) = self.s.shape();
        let mut out = DMatrix::zeros(k + 1, n);
        out.rows_mut(0, k).copy_from(&self.s);
        // u = v - |v| e_1, its first entry without cancellation when v_1 > 0 (Golub and
        // Van Loan, algorithm 5.1.1).
        let tail: f64 = self.v.iter().skip(1).map(|x| x * x).sum();
        let norm = (self.v[0] * self.v[0] + tail).sqrt();
        let mut u = self.v.clone();
        u[0] = if self.v[0] > 0.0 {
            -tail / (self.v[0] + norm)
        } else {
            self.v[0] - norm
        };
        let uu = u.norm_squared();
        if !(uu > 0.0) {
            return out;
        }
        for mut col in out.column_iter_mut() {
            let f = 2.0 * u.dot(&col) / uu;
            col.axpy(-f, &u, 1.0);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3-unknown problem of two "cycles": unknown 0 moves both, 1 only the first, 2 only
    /// the second; one cycle has fewer rows than columns (kept as it is).
    fn problem() -> (Vec<Block>, Vec<Vec<f64>>, DMatrix<f64>, DVector<f64>) {
        let a = DMatrix::from_fn(7, 2, |i, j| {
            ((i * 3 + j * 5) as f64 * 0.37).sin() + j as f64
        });
        let b = DMatrix::from_fn(1, 2, |_, j| 0.5 + j as f64);
        let ra: Vec<f64> = (0..7).map(|i| (i as f64 * 0.9).cos()).collect();
        let rb = vec![0.25];
        let mut dense = DMatrix::zeros(8, 3);
        for i in 0..7 {
            dense[(i, 0)] = a[(i, 0)];
            dense[(i, 1)] = a[(i, 1)];
        }
        dense[(7, 0)] = b[(0, 0)];
        dense[(7, 2)] = b[(0, 1)];
        let r = DVector::from_iterator(8, ra.iter().chain(&rb).copied());
        let blocks = vec![
            Block {
                columns: vec![0, 1],
                values: a,
            },
            Block {
                columns: vec![0, 2],
                values: b,
            },
        ];
        (blocks, vec![ra, rb], dense, r)
    }

    #[test]
    fn reduced_problem_has_the_normal_equations_and_the_norm_of_the_whole() {
        let (blocks, residuals, j, r) = problem();
        let red = reduce(&blocks, &residuals, 3);
        assert_eq!(red.s.shape(), (3, 3));
        let close = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).abs().max() < 1e-13;
        assert!(close(&(red.s.transpose() * &red.s), &(j.transpose() * &j)));
        let jtr = j.transpose() * &r;
        assert!((red.s.transpose() * red.v.rows(0, 3) - &jtr).abs().max() < 1e-13);
        assert!((red.v.norm() - r.norm()).abs() < 1e-13);
        // What LM is handed: residuals |r| e_1 and H [S; 0].
        let rot = red.rotated();
        let e1 = DVector::from_fn(4, |i, _| if i == 0 { r.norm() } else { 0.0 });
        assert!(close(&(rot.transpose() * &rot), &(j.transpose() * &j)));
        assert!((rot.transpose() * e1 - jtr).abs().max() < 1e-13);
    }
}
