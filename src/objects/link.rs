//! The spring–dashpot law shared by `Spring`, `Cable` and `NetPanel`: one place for the
//! force, its derivatives and their structure, so that every object using it stays exactly
//! consistent between f and its Jacobian.
//!
//! A link joins end `a` to end `b`; with `d = p_b − p_a`, `L = |d|` and `dv = v_b − v_a`
//! the force on end `a` is
//!
//! ```text
//!   F_a = k (L − L0) d/L + c dv = k (1 − L0/L) d + c dv          F_b = −F_a
//!   ∂F_a/∂p_b = K = k [(1 − L0/L) I + (L0/L³) d dᵀ]              ∂F_a/∂p_a = −K
//!   ∂F_a/∂v_b = c I                                              ∂F_a/∂v_a = −c I
//! ```
//!
//! (the isotropic dashpot of `chain` problem of the CVODE 6.4.1 reference runs).
//!
//! Short links: with `L0 > 0` the direction `d/L` is undefined at `L = 0` and `K` grows like
//! `k L0/L`. Below `L_min = MIN_LENGTH_FRACTION · L0` the law uses `L_min` in place of `L` in
//! the ratio `L0/L`, i.e. `F_a = k (1 − L0/L_min) d + c dv`, with `K = k (1 − L0/L_min) I`
//! the exact derivative of that branch. The force is continuous at `L_min`, finite and
//! NaN-free down to `d = 0` (where it vanishes), and f and ∂f agree on each branch. With
//! `L0 = 0` the law is exactly linear, `F_a = k d + c dv`, and needs no special case.

/// A 3-vector.
pub(crate) type Vec3 = [f64; 3];
/// A 3×3 matrix, row-major.
pub(crate) type Mat3 = [[f64; 3]; 3];

/// Below this fraction of the rest length a link is treated as having length
/// `MIN_LENGTH_FRACTION · L0` in the ratio `L0/L` (see the module documentation).
pub(crate) const MIN_LENGTH_FRACTION: f64 = 1e-8;

/// Hooke spring with rest length in parallel with an isotropic linear dashpot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SpringLaw {
    pub stiffness: f64,
    pub damping: f64,
    pub rest_length: f64,
}

impl SpringLaw {
    /// `L0/L` (with the short-link regularisation) and whether `L` is on the regular branch,
    /// where the `d dᵀ` term of `K` exists.
    #[inline]
    fn rest_ratio(&self, d: &Vec3) -> (f64, f64, bool) {
        if self.rest_length == 0.0 {
            return (0.0, 0.0, false);
        }
        let length = norm(d);
        let min_length = MIN_LENGTH_FRACTION * self.rest_length;
        if length > min_length {
            (self.rest_length / length, length, true)
        } else {
            (self.rest_length / min_length, length, false)
        }
    }

    /// Force on end `a` for `d = p_b − p_a`, `dv = v_b − v_a`.
    #[inline]
    pub fn force(&self, d: &Vec3, dv: &Vec3) -> Vec3 {
        let (ratio, _, _) = self.rest_ratio(d);
        let s = self.stiffness * (1.0 - ratio);
        [s * d[0] + self.damping * dv[0], s * d[1] + self.damping * dv[1], s * d[2] + self.damping * dv[2]]
    }

    /// `K = ∂F_a/∂p_b` (= −∂F_a/∂p_a) at `d = p_b − p_a`.
    #[inline]
    pub fn stiffness_matrix(&self, d: &Vec3) -> Mat3 {
        let (ratio, length, regular) = self.rest_ratio(d);
        let diag = self.stiffness * (1.0 - ratio);
        let outer = if regular { self.stiffness * ratio / (length * length) } else { 0.0 };
        let mut k = [[0.0; 3]; 3];
        for (i, row) in k.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = outer * d[i] * d[j];
            }
            row[i] += diag;
        }
        k
    }

    /// Which entries of `K` are structurally non-zero: none without stiffness, the diagonal
    /// for a zero rest length (the law is then `k d`), all nine otherwise.
    pub fn stiffness_structure(&self) -> [[bool; 3]; 3] {
        let mut s = [[false; 3]; 3];
        if self.stiffness != 0.0 {
            for (i, row) in s.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = i == j || self.rest_length != 0.0;
                }
            }
        }
        s
    }

    /// The (row, col) entries of `K` that [`SpringLaw::stiffness_structure`] marks.
    pub fn stiffness_entries(&self) -> impl Iterator<Item = (usize, usize)> {
        let s = self.stiffness_structure();
        (0..3).flat_map(move |i| (0..3).filter(move |&j| s[i][j]).map(move |j| (i, j)))
    }

    /// Whether the dashpot exists (its derivative `c I` is structurally non-zero).
    pub fn has_damping(&self) -> bool {
        self.damping != 0.0
    }
}

#[inline]
pub(crate) fn sub(a: &[f64], b: &[f64]) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn norm(v: &Vec3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn central_k(law: &SpringLaw, d: Vec3) -> Mat3 {
        let mut k = [[0.0; 3]; 3];
        for j in 0..3 {
            let h = 1e-6 * norm(&d).min(1.0);
            let (mut dp, mut dm) = (d, d);
            dp[j] += h;
            dm[j] -= h;
            let (fp, fm) = (law.force(&dp, &[0.0; 3]), law.force(&dm, &[0.0; 3]));
            for i in 0..3 {
                k[i][j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        k
    }

    #[test]
    fn force_magnitude_is_hooke_along_the_link() {
        let law = SpringLaw { stiffness: 200.0, damping: 0.0, rest_length: 1.5 };
        let d = [1.2, -2.0, 0.9];
        let f = law.force(&d, &[0.0; 3]);
        let l = norm(&d);
        // |F| = k (L − L0), directed along d (stretched: pulls a toward b).
        assert!((norm(&f) - 200.0 * (l - 1.5)).abs() < 1e-12 * norm(&f));
        let cross = [f[1] * d[2] - f[2] * d[1], f[2] * d[0] - f[0] * d[2], f[0] * d[1] - f[1] * d[0]];
        assert!(norm(&cross) < 1e-12 * norm(&f) * l);
        assert!(f[0] * d[0] + f[1] * d[1] + f[2] * d[2] > 0.0);
    }

    #[test]
    fn stiffness_matrix_matches_differences_on_both_branches() {
        let law = SpringLaw { stiffness: 50.0, damping: 3.0, rest_length: 2.0 };
        for d in [[0.3, -1.1, 0.7], [3.0, 1.0, -2.0], [1e-10, -2e-10, 5e-10]] {
            let k = law.stiffness_matrix(&d);
            let fd = central_k(&law, d);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((k[i][j] - fd[i][j]).abs() <= 1e-6 * (1.0 + k[i][j].abs()), "{d:?} ({i},{j})");
                }
            }
        }
    }

    #[test]
    fn zero_length_is_finite_and_zero_rest_length_is_linear() {
        let law = SpringLaw { stiffness: 10.0, damping: 1.0, rest_length: 1.0 };
        let f = law.force(&[0.0; 3], &[1.0, 2.0, 3.0]);
        assert_eq!(f, [1.0, 2.0, 3.0]);
        assert!(law.stiffness_matrix(&[0.0; 3]).iter().flatten().all(|v| v.is_finite()));
        let linear = SpringLaw { stiffness: 10.0, damping: 0.0, rest_length: 0.0 };
        assert_eq!(linear.force(&[0.0; 3], &[0.0; 3]), [0.0; 3]);
        assert_eq!(linear.force(&[1.0, -2.0, 0.5], &[0.0; 3]), [10.0, -20.0, 5.0]);
        assert_eq!(linear.stiffness_entries().collect::<Vec<_>>(), vec![(0, 0), (1, 1), (2, 2)]);
        assert_eq!(law.stiffness_entries().count(), 9);
    }
}
