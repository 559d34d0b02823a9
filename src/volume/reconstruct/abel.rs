//! The Abel inversion of one image row across the axis, with the axis in the sky plane.
//!
//! A body of revolution seen side-on projects each slice across its axis to one row:
//! `p(b) = ∫ f(√(b² + z²)) dz`, the Abel transform of the slice's radial profile `f(ρ)`.
//! The profile is piecewise linear on rings one sample apart (`f_j` at `ρ = j`, zero beyond
//! the last), so `p = L f` with the same matrix `L` for every row: its entries are the
//! chord integrals of the hat functions, computed once by quadrature.
//!
//! Onion peeling (back-substitution in the triangular `L`) amplifies noise at the axis and
//! goes negative. Instead each row solves `min ½‖L f − p‖² + ½λ‖D f‖², f ≥ 0` with `D` the
//! second difference, by FISTA (accelerated projected gradient) on the precomputed normal
//! matrix `M = LᵀL + λDᵀD`, so a row costs `O(n²)` per iteration and no allocation.

/// Quadrature step along the line of sight for the matrix entries.
const DZ: f64 = 1.0 / 32.0;

/// The Abel matrix `L` (row-major, `n × n`): row `i` is the sample at `b = i`, column `j` the
/// hat function centred at `ρ = j`.
pub fn matrix(n: usize) -> Vec<f64> {
    let mut l = vec![0.0; n * n];
    let top = (n - 1) as f64;
    for i in 0..n {
        let b = i as f64;
        let mut z = 0.5 * DZ;
        loop {
            let rho = (b * b + z * z).sqrt();
            if rho >= top {
                break;
            }
            let j = rho.floor() as usize;
            let t = rho - j as f64;
            // Both halves of the chord (z < 0 and z > 0).
            l[i * n + j] += 2.0 * (1.0 - t) * DZ;
            l[i * n + j + 1] += 2.0 * t * DZ;
            z += DZ;
        }
    }
    l
}

/// A regularised non-negative Abel solver for rows of `n` samples.
#[derive(Clone, Debug)]
pub struct AbelSolver {
    n: usize,
    /// `L`, row-major.
    l: Vec<f32>,
    /// `LᵀL + λDᵀD`, row-major.
    m: Vec<f32>,
    /// `1 / diag(m)`: the Jacobi preconditioner. The axis ring's hat function projects
    /// into few samples, so its column of `m` is tiny and plain gradient steps would creep.
    inv_diag: Vec<f32>,
    /// The largest eigenvalue of the preconditioned `m`: the step's Lipschitz constant.
    lipschitz: f32,
    pub iterations: usize,
}

impl AbelSolver {
    /// `smooth` is λ relative to the mean diagonal of `LᵀL`.
    pub fn new(n: usize, smooth: f64) -> Self {
        let n = n.max(2);
        let l = matrix(n);
        let mut m = vec![0.0f64; n * n];
        for i in 0..n {
            for k in 0..n {
                let lik = l[i * n + k];
                if lik == 0.0 {
                    continue;
                }
                for j in 0..n {
                    m[k * n + j] += lik * l[i * n + j];
                }
            }
        }
        let mean_diag = (0..n).map(|i| m[i * n + i]).sum::<f64>() / n as f64;
        let lambda = smooth * mean_diag;
        // DᵀD of the second difference: the stencil (1, −2, 1) per interior sample.
        for r in 1..n - 1 {
            let stencil = [(r - 1, 1.0), (r, -2.0), (r + 1, 1.0)];
            for &(a, wa) in &stencil {
                for &(b, wb) in &stencil {
                    m[a * n + b] += lambda * wa * wb;
                }
            }
        }
        let inv_diag: Vec<f64> = (0..n).map(|i| 1.0 / m[i * n + i].max(1e-12)).collect();
        // Power iteration on D^-½ M D^-½ from a positive vector (symmetric positive definite).
        let mut v = vec![1.0f64; n];
        let mut eig = 0.0;
        for _ in 0..100 {
            let mv: Vec<f64> = (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| (inv_diag[i] * inv_diag[j]).sqrt() * m[i * n + j] * v[j])
                        .sum()
                })
                .collect();
            let norm = mv.iter().map(|x| x * x).sum::<f64>().sqrt();
            eig = norm / v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v = mv.iter().map(|x| x / norm).collect();
        }
        Self {
            n,
            l: l.iter().map(|&x| x as f32).collect(),
            m: m.iter().map(|&x| x as f32).collect(),
            inv_diag: inv_diag.iter().map(|&x| x as f32).collect(),
            lipschitz: (eig * 1.01) as f32,
            iterations: 400,
        }
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The projection `L f` of a profile.
    pub fn project(&self, f: &[f32]) -> Vec<f32> {
        let n = self.n;
        (0..n)
            .map(|i| (0..n).map(|j| self.l[i * n + j] * f[j]).sum())
            .collect()
    }

    /// The non-negative, smooth profile whose projection best matches `p` (`p.len() == n`).
    pub fn solve(&self, p: &[f32]) -> Vec<f32> {
        let n = self.n;
        let mut x = vec![0.0f32; n];
        if p.iter().all(|&v| v <= 0.0) {
            return x;
        }
        // q = Lᵀ p
        let mut q = vec![0.0f32; n];
        for (row, &pi) in self.l.chunks_exact(n).zip(p) {
            if pi == 0.0 {
                continue;
            }
            for (qj, lij) in q.iter_mut().zip(row) {
                *qj += lij * pi;
            }
        }
        let step = 1.0 / self.lipschitz;
        let mut y = x.clone();
        let mut x_new = vec![0.0f32; n];
        let mut t = 1.0f32;
        for _ in 0..self.iterations {
            let mut change = 0.0f32;
            let mut size = 0.0f32;
            for i in 0..n {
                let row = &self.m[i * n..(i + 1) * n];
                let g: f32 = row.iter().zip(&y).map(|(a, b)| a * b).sum::<f32>() - q[i];
                x_new[i] = (y[i] - step * self.inv_diag[i] * g).max(0.0);
                change = change.max((x_new[i] - x[i]).abs());
                size = size.max(x_new[i]);
            }
            let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            let beta = (t - 1.0) / t_next;
            for i in 0..n {
                y[i] = x_new[i] + beta * (x_new[i] - x[i]);
            }
            std::mem::swap(&mut x, &mut x_new);
            t = t_next;
            if change <= 1e-6 * size {
                break;
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_integrates_a_constant_disc_to_its_chords() {
        // f = 1 on ρ ≤ n−1 (all hats at 1 sum to 1 there): p(b) = 2√((n−1)² − b²).
        let n = 40;
        let l = matrix(n);
        for i in [0usize, 10, 30] {
            let p: f64 = (0..n).map(|j| l[i * n + j]).sum();
            let chord = 2.0 * (((n - 1) * (n - 1) - i * i) as f64).sqrt();
            assert!((p - chord).abs() < 0.05, "b={i}: {p} vs {chord}");
        }
    }

    #[test]
    fn recovers_a_gaussian_profile() {
        let n = 48;
        let solver = AbelSolver::new(n, 1e-4);
        let f: Vec<f32> = (0..n).map(|j| (-(j as f32 / 12.0).powi(2)).exp()).collect();
        let p = solver.project(&f);
        let g = solver.solve(&p);
        let err = f
            .iter()
            .zip(&g)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(err < 0.05, "max profile error {err}");
        assert!(g.iter().all(|&v| v >= 0.0));
    }
}
