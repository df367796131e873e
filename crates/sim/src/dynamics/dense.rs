//! Dense solves for the small per-region systems of a foam (one row per bubble: tens
//! to a few hundred): Cholesky for the symmetric positive definite ones (Golub & Van
//! Loan, Matrix Computations, alg. 4.2.1), LU with partial pivoting for the rest. At
//! this size a hand-written O(R³) loop costs microseconds to a few milliseconds and
//! needs no dependency.

/// Solves `A x = b` in place for symmetric positive definite `A` (row-major `n × n`,
/// only its lower triangle read; overwritten by the factor `L`), leaving `x` in `b`.
/// `Err(k)` when pivot `k` is not positive (the matrix is singular or indefinite:
/// for a foam, some set of bubbles never reaches the outside).
pub(crate) fn cholesky_solve(a: &mut [f64], b: &mut [f64]) -> Result<(), usize> {
    let n = b.len();
    debug_assert_eq!(a.len(), n * n);
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}

/// Solves `A x = b` in place for a general square `A` (row-major, overwritten) by
/// Gaussian elimination with partial pivoting (Golub & Van Loan, alg. 3.4.1),
/// leaving `x` in `b`. `Err(k)` when column `k` has no usable pivot (singular).
pub(crate) fn lu_solve(a: &mut [f64], b: &mut [f64]) -> Result<(), usize> {
    let n = b.len();
    debug_assert_eq!(a.len(), n * n);
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for j in 0..n {
        let p = (j..n)
            .max_by(|&x, &y| a[x * n + j].abs().total_cmp(&a[y * n + j].abs()))
            .unwrap_or(j);
        let pivot = a[p * n + j];
        if !(pivot.abs() > scale * 1e-14 && pivot.is_finite()) {
            return Err(j);
        }
        if p != j {
            for k in 0..n {
                a.swap(p * n + k, j * n + k);
            }
            b.swap(p, j);
        }
        for i in j + 1..n {
            let f = a[i * n + j] / pivot;
            if f != 0.0 {
                for k in j + 1..n {
                    a[i * n + k] -= f * a[j * n + k];
                }
                b[i] -= f * b[j];
            }
        }
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system_and_rejects_a_singular_one() {
        // A = M Mᵀ + I for a fixed M: SPD; check A x = b by multiplying back.
        let n = 5;
        let m: Vec<f64> = (0..n * n).map(|k| ((k * 7 % 11) as f64) - 5.0).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| m[i * n + k] * m[j * n + k]).sum::<f64>()
                    + if i == j { 1.0 } else { 0.0 };
            }
        }
        let b: Vec<f64> = (0..n).map(|i| i as f64 - 1.5).collect();
        let (mut f, mut x) = (a.clone(), b.clone());
        cholesky_solve(&mut f, &mut x).unwrap();
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| a[i * n + j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-10, "row {i}: {ax} vs {}", b[i]);
        }
        // The same system unsymmetrised by a row swap, through LU.
        let (mut f, mut x) = (a.clone(), b.clone());
        for k in 0..n {
            f.swap(k, n + k);
        }
        x.swap(0, 1);
        lu_solve(&mut f, &mut x).unwrap();
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| a[i * n + j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-10, "LU row {i}: {ax} vs {}", b[i]);
        }
        assert_eq!(lu_solve(&mut [1.0, 2.0, 2.0, 4.0], &mut [1.0, 0.0]), Err(1));
        // Rows summing to zero (a graph Laplacian without a grounded node).
        let mut l = vec![1.0, -1.0, -1.0, 1.0];
        assert_eq!(cholesky_solve(&mut l, &mut [1.0, 0.0]), Err(1));
    }
}
