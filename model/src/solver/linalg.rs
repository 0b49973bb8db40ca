//! The small dense linear algebra of the integrators: the Rosenbrock stages' LU solves, and
//! the eigenvalues the paper scheme's stability checks need.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

/// The LU factors of an N x N matrix with partial pivoting, P A = L U: the Rosenbrock
/// stages solve with one factorisation (about N^3 / 3 multiplications, then N^2 a solve,
/// where Gauss-Jordan's inverse costs N^3 and each product with it N^2).
#[derive(Debug, Clone, Copy)]
pub(super) struct Lu<const N: usize> {
    /// L below the diagonal (its unit diagonal not stored), U on and above it, rows in
    /// pivot order.
    lu: [[f64; N]; N],
    /// 1 / U's diagonal.
    inv_diag: [f64; N],
    /// The row of A in each row of the factors.
    perm: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// Factors `a`, or None when a pivot is zero or not finite (singular, or NaN inside).
    // Inlined into the step, whose iteration matrix then stays in registers.
    #[inline(always)]
    pub(super) fn new(mut a: [[f64; N]; N]) -> Option<Lu<N>> {
        let mut perm = [0; N];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        let mut inv_diag = [0.0; N];
        for col in 0..N {
            // Partial pivoting by compare-and-exchange: each row below is exchanged with the
            // pivot row when its entry is larger, by selects rather than branches (the pivot
            // pattern changes with the state, and a mispredicted branch costs more than
            // the whole exchange); the pivot row ends with the largest entry, as argmax would.
            for row in col + 1..N {
                let larger = a[row][col].abs() > a[col][col].abs();
                for c in 0..N {
                    let (x, y) = (a[col][c], a[row][c]);
                    a[col][c] = if larger { y } else { x };
                    a[row][c] = if larger { x } else { y };
                }
                let (x, y) = (perm[col], perm[row]);
                perm[col] = if larger { y } else { x };
                perm[row] = if larger { x } else { y };
            }
            if a[col][col] == 0.0 || !a[col][col].is_finite() {
                return None;
            }
            let d = 1.0 / a[col][col];
            inv_diag[col] = d;
            for row in col + 1..N {
                let f = a[row][col] * d;
                a[row][col] = f;
                for c in col + 1..N {
                    a[row][c] -= f * a[col][c];
                }
            }
        }
        Some(Lu {
            lu: a,
            inv_diag,
            perm,
        })
    }

    /// x with A x = b.
    pub(super) fn solve(&self, b: &[f64; N]) -> [f64; N] {
        let mut x = [0.0; N];
        for i in 0..N {
            let mut s = b[self.perm[i]];
            for j in 0..i {
                s -= self.lu[i][j] * x[j];
            }
            x[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = x[i];
            for j in i + 1..N {
                s -= self.lu[i][j] * x[j];
            }
            x[i] = s * self.inv_diag[i];
        }
        x
    }
}

/// Eigenvalues (re, im) of a small matrix.
pub fn eigenvalues<const N: usize>(a: &[[f64; N]; N]) -> Vec<(f64, f64)> {
    // Characteristic polynomial lambda^N + c[N-1] lambda^(N-1) + ... + c[0].
    let mut coef = vec![0.0; N + 1];
    coef[N] = 1.0;
    let mut m = [[0.0; N]; N];
    for k in 1..=N {
        let mut next = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                let mut s = 0.0;
                for l in 0..N {
                    s += a[i][l] * m[l][j];
                }
                next[i][j] = s + if i == j { coef[N - k + 1] } else { 0.0 };
            }
        }
        m = next;
        let mut tr = 0.0;
        for i in 0..N {
            for l in 0..N {
                tr += a[i][l] * m[l][i];
            }
        }
        coef[N - k] = -tr / k as f64;
    }
    let radius = 1.0 + coef[..N].iter().map(|c| c.abs()).fold(0.0, f64::max);
    type C = (f64, f64);
    let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let div = |a: C, b: C| {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let eval = |z: C| {
        let mut p = (1.0, 0.0);
        for k in (0..N).rev() {
            p = mul(p, z);
            p.0 += coef[k];
        }
        p
    };
    let mut roots: Vec<C> = (0..N)
        .map(|k| {
            let ang = 0.4 + 2.0 * std::f64::consts::PI * k as f64 / N as f64;
            (radius * 0.5 * ang.cos(), radius * 0.5 * ang.sin())
        })
        .collect();
    for _ in 0..2000 {
        let mut change: f64 = 0.0;
        for i in 0..N {
            let mut den = (1.0, 0.0);
            for j in 0..N {
                if i != j {
                    den = mul(den, (roots[i].0 - roots[j].0, roots[i].1 - roots[j].1));
                }
            }
            if den.0 == 0.0 && den.1 == 0.0 {
                den = (1e-300, 0.0);
            }
            let d = div(eval(roots[i]), den);
            roots[i] = (roots[i].0 - d.0, roots[i].1 - d.1);
            change = change.max(d.0.abs().max(d.1.abs()) / radius);
        }
        if change < 1e-15 {
            break;
        }
    }
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_with_a_row_swap_and_refuses_a_singular_matrix() {
        // Needs a row swap (zero first pivot); the inverse by hand (python3 numpy.linalg.inv):
        // [[0, 2, 1], [1, 0, 0], [4, 1, 3]]^-1 = [[0, 1, 0], [0.6, 0.8, -0.2],
        // [-0.2, -1.6, 0.4]], whose column j solves A x = e_j.
        let a = [[0.0, 2.0, 1.0], [1.0, 0.0, 0.0], [4.0, 1.0, 3.0]];
        let lu = Lu::new(a).expect("regular");
        let want = [[0.0, 1.0, 0.0], [0.6, 0.8, -0.2], [-0.2, -1.6, 0.4]];
        for j in 0..3 {
            let mut e = [0.0; 3];
            e[j] = 1.0;
            let x = lu.solve(&e);
            for i in 0..3 {
                assert!((x[i] - want[i][j]).abs() < 1e-14, "{x:?}");
            }
        }
        assert!(Lu::new([[1.0, 2.0], [2.0, 4.0]]).is_none());
    }

    #[test]
    fn eigenvalues_of_a_damped_oscillator_and_a_stiff_mode() {
        // [[0, 1], [-k, -c]] with k = 144, c = 0.72: lambda = -0.36 +- i sqrt(144 - 0.1296)
        // = -0.36 +- 11.99460i; block-diagonal with -180.
        let a = [[0.0, 1.0, 0.0], [-144.0, -0.72, 0.0], [0.0, 0.0, -180.0]];
        let mut ev = eigenvalues(&a);
        ev.sort_by(|x, y| x.1.total_cmp(&y.1));
        let stiff = ev.iter().find(|e| e.1.abs() < 1e-9).expect("real root");
        assert!((stiff.0 + 180.0).abs() < 1e-8, "{ev:?}");
        assert!(
            (ev[2].0 + 0.36).abs() < 1e-9 && (ev[2].1 - 11.994_598).abs() < 1e-5,
            "{ev:?}"
        );
    }
}
