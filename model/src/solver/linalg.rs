//! The small dense linear algebra of the integrators: the Rosenbrock stages' matrix inverse
//! and product, and the eigenvalues the paper scheme's stability checks need.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

/// The inverse of an N x N matrix by Gauss-Jordan elimination with partial pivoting (one
/// pass, the rows' updates independent of each other), or None when a pivot is zero or not
/// finite.
pub(super) fn invert<const N: usize>(mut a: [[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut inv = [[0.0; N]; N];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..N {
        let mut piv = col;
        for row in col + 1..N {
            if a[row][col].abs() > a[piv][col].abs() {
                piv = row;
            }
        }
        if a[piv][col] == 0.0 || !a[piv][col].is_finite() {
            return None;
        }
        a.swap(col, piv);
        inv.swap(col, piv);
        let d = 1.0 / a[col][col];
        for c in 0..N {
            a[col][c] *= d;
            inv[col][c] *= d;
        }
        for row in 0..N {
            if row == col {
                continue;
            }
            let f = a[row][col];
            for c in 0..N {
                a[row][c] -= f * a[col][c];
                inv[row][c] -= f * inv[col][c];
            }
        }
    }
    Some(inv)
}

/// The product of a matrix and a vector.
pub(super) fn mat_vec<const N: usize>(a: &[[f64; N]; N], x: &[f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for i in 0..N {
        for j in 0..N {
            y[i] += a[i][j] * x[j];
        }
    }
    y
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
    fn gauss_jordan_inverts_and_refuses_a_singular_matrix() {
        // Needs a row swap (zero first pivot); the inverse by hand (python3 numpy.linalg.inv):
        // [[0, 2, 1], [1, 0, 0], [4, 1, 3]]^-1 = [[0, 1, 0], [0.6, 0.8, -0.2],
        // [-0.2, -1.6, 0.4]].
        let a = [[0.0, 2.0, 1.0], [1.0, 0.0, 0.0], [4.0, 1.0, 3.0]];
        let inv = invert(a).expect("regular");
        let want = [[0.0, 1.0, 0.0], [0.6, 0.8, -0.2], [-0.2, -1.6, 0.4]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((inv[i][j] - want[i][j]).abs() < 1e-14, "{inv:?}");
            }
        }
        assert_eq!(invert([[1.0, 2.0], [2.0, 4.0]]), None);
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
