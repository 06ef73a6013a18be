//! Block elimination for the Newton matrices of the five-bar DAEs ([`BlockLu`]), plugged into
//! IDA as a [`DirectSolver`].

use crate::physics::fast::ARMS;
use crate::sundials::{DirectSolver, FixedLu};

/// Block elimination for the Newton matrices of the five-bar DAEs (N = 8 + NZ unknowns
/// q' (4), v (4), multipliers z (NZ)):
/// ```text
///     [ A  -I  C1 ]   rows F1 (q̇' = v + ...)       A  = ∂F1/∂q' (c_j I - H_μ)
/// J = [ K   M  C2 ]   rows F2 (dynamics)            M  = ∂F2/∂v + c_j D'
///     [ R   S   0 ]   rows of the constraints       C1, C2, R, S: constraint blocks
/// ```
/// x_v = A x_q + C1 z - b1 eliminates v; N = K + M A (4 × 4), G = N⁻¹ (M C1 + C2) and the
/// Schur complement S C1 - (R + S A) G (NZ × NZ, evaluated without its cancelling leading
/// terms) leave three small LU factorisations instead of one of size N. The pattern (-I block, zero
/// block) is checked at every setup; a matrix without it, or a singular N or Schur complement,
/// is solved by the dense [`FixedLu`] instead. GGL: NZ = 4 (z = λ, μ), index 1: NZ = 2 (z = λ).
#[derive(Clone, Debug)]
pub struct BlockLu<const NZ: usize, const N: usize> {
    a: nalgebra::Matrix4<f64>,
    m: nalgebra::Matrix4<f64>,
    c1: nalgebra::SMatrix<f64, 4, NZ>,
    sc: nalgebra::SMatrix<f64, NZ, 4>,
    k: nalgebra::Matrix4<f64>,
    mk: nalgebra::Matrix4<f64>,
    mc2: nalgebra::SMatrix<f64, 4, NZ>,
    r: nalgebra::SMatrix<f64, NZ, 4>,
    e: nalgebra::SMatrix<f64, NZ, 4>,
    g: nalgebra::SMatrix<f64, 4, NZ>,
    minv: nalgebra::Matrix4<f64>,
    ninv: nalgebra::Matrix4<f64>,
    s_lu: FixedLu<NZ>,
    dense: FixedLu<N>,
    use_dense: bool,
    ok: bool,
}

/// [`BlockLu`] for the GGL DAE (12 unknowns).
pub type GglBlockLu = BlockLu<4, 12>;
/// [`BlockLu`] for the index-1 DAE (10 unknowns).
pub type Index1BlockLu = BlockLu<2, 10>;

impl<const NZ: usize, const N: usize> Default for BlockLu<NZ, N> {
    fn default() -> Self {
        assert_eq!(N, 8 + NZ, "BlockLu<NZ, N> needs N = 8 + NZ");
        BlockLu {
            a: nalgebra::Matrix4::zeros(),
            m: nalgebra::Matrix4::zeros(),
            c1: nalgebra::SMatrix::zeros(),
            sc: nalgebra::SMatrix::zeros(),
            k: nalgebra::Matrix4::zeros(),
            mk: nalgebra::Matrix4::zeros(),
            mc2: nalgebra::SMatrix::zeros(),
            r: nalgebra::SMatrix::zeros(),
            e: nalgebra::SMatrix::zeros(),
            g: nalgebra::SMatrix::zeros(),
            minv: nalgebra::Matrix4::zeros(),
            ninv: nalgebra::Matrix4::zeros(),
            s_lu: FixedLu::default(),
            dense: FixedLu::default(),
            use_dense: false,
            ok: false,
        }
    }
}

/// Inverse of a 4 × 4 matrix. The five-bar's blocks couple only the joints of one arm,
/// (q1, q3) and (q2, q4): when the entries between the arms are zero, two 2 × 2 inverses.
#[inline]
fn inverse4(m: &nalgebra::Matrix4<f64>) -> Option<nalgebra::Matrix4<f64>> {
    const PAIRS: [[usize; 2]; 2] = [[ARMS[0].0, ARMS[0].1], [ARMS[1].0, ARMS[1].1]];
    let decoupled = PAIRS[0].iter().all(|&i| PAIRS[1].iter().all(|&j| m[(i, j)] == 0.0 && m[(j, i)] == 0.0));
    if !decoupled {
        return m.try_inverse();
    }
    let mut inv = nalgebra::Matrix4::zeros();
    for [a, p] in PAIRS {
        let (m11, m12, m21, m22) = (m[(a, a)], m[(a, p)], m[(p, a)], m[(p, p)]);
        let det = m11 * m22 - m12 * m21;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let r = 1.0 / det;
        inv[(a, a)] = m22 * r;
        inv[(a, p)] = -m12 * r;
        inv[(p, a)] = -m21 * r;
        inv[(p, p)] = m11 * r;
    }
    Some(inv)
}

impl<const NZ: usize, const N: usize> BlockLu<NZ, N> {
    /// Whether the last factorisation fell back to the dense LU.
    pub fn used_dense(&self) -> bool {
        self.use_dense
    }

    #[inline]
    fn factor_blocks(&mut self, data: &[f64]) -> bool {
        let at = |i: usize, j: usize| data[j * N + i];
        for j in 0..4 {
            for i in 0..4 {
                if at(i, 4 + j) != if i == j { -1.0 } else { 0.0 } {
                    return false;
                }
            }
        }
        for j in 8..N {
            for i in 8..N {
                if at(i, j) != 0.0 {
                    return false;
                }
            }
        }
        let mut c2 = nalgebra::SMatrix::<f64, 4, NZ>::zeros();
        for j in 0..4 {
            for i in 0..4 {
                self.a[(i, j)] = at(i, j);
                self.k[(i, j)] = at(4 + i, j);
                self.m[(i, j)] = at(4 + i, 4 + j);
            }
            for c in 0..NZ {
                self.c1[(j, c)] = at(j, 8 + c);
                c2[(j, c)] = at(4 + j, 8 + c);
                self.r[(c, j)] = at(8 + c, j);
                self.sc[(c, j)] = at(8 + c, 4 + j);
            }
        }
        // Eliminate v with the large pivot block M (as partial pivoting would):
        // x_v = M⁻¹ (b2 - K x_q - C2 z). Then N = A + M⁻¹ K, W = C1 + M⁻¹ C2, E = R - Sc M⁻¹ K,
        // G = N⁻¹ W and the Schur complement -(E G + Sc M⁻¹ C2).
        // M = ∂F2/∂v + c_j D' and N = A + M⁻¹K ≈ c_j I are well conditioned: explicit 4 × 4
        // inverses (cofactors) are accurate and cheaper than triangular solves.
        let Some(minv) = inverse4(&self.m) else { return false };
        let mk = minv * self.k;
        let mc2 = minv * c2;
        let Some(ninv) = inverse4(&(self.a + mk)) else { return false };
        self.g = ninv * (self.c1 + mc2);
        self.minv = minv;
        self.ninv = ninv;
        self.mk = mk;
        self.mc2 = mc2;
        self.e = self.r - self.sc * mk;
        let schur = -(self.e * self.g + self.sc * mc2);
        self.s_lu.factor(schur.as_slice())
    }
}

impl<const NZ: usize, const N: usize> DirectSolver for BlockLu<NZ, N> {
    const N: usize = N;

    #[inline]
    fn factor(&mut self, data: &[f64]) -> bool {
        self.ok = false;
        self.use_dense = !self.factor_blocks(data);
        self.ok = if self.use_dense { self.dense.factor(data) } else { true };
        self.ok
    }

    #[inline]
    fn solve(&self, x: &mut [f64]) -> bool {
        if !self.ok {
            return false;
        }
        if self.use_dense {
            return DirectSolver::solve(&self.dense, x);
        }
        let b1 = nalgebra::Vector4::from_column_slice(&x[0..4]);
        let b2 = nalgebra::Vector4::from_column_slice(&x[4..8]);
        let bc = nalgebra::SVector::<f64, NZ>::from_column_slice(&x[8..N]);
        // x_q = N⁻¹ (b1 + M⁻¹ b2 - W z) = y - G z, E x_q - Sc M⁻¹ C2 z = bc - Sc M⁻¹ b2.
        let mb2 = self.minv * b2;
        let y = self.ninv * (b1 + mb2);
        let mut z: [f64; NZ] = (bc - self.sc * mb2 - self.e * y).into();
        self.s_lu.solve(&mut z);
        let z = nalgebra::SVector::<f64, NZ>::from(z);
        let xq = y - self.g * z;
        // x_v from its pivot rows F2: x_v = M⁻¹ (b2 - K x_q - C2 z) = M⁻¹ b2 - M⁻¹K x_q - M⁻¹C2 z.
        let xv = mb2 - self.mk * xq - self.mc2 * z;
        x[0..4].copy_from_slice(xq.as_slice());
        x[4..8].copy_from_slice(xv.as_slice());
        x[8..N].copy_from_slice(z.as_slice());
        true
    }
}

/// The Newton matrices of the DAEs with gear play: the rigid unknowns (NR, solved by the block
/// elimination `B`) and the four motor-side ones (θm1, θm2, ωm1, ωm2) last:
/// ```text
/// J = [ J_rr  J_rm ]   J_rm: the contact torques in F2 (columns θm, ωm)
///     [ J_mr  J_mm ]   J_mr: the contact torques in F6 (columns q_i, v_i), J_mm the motor rows
/// ```
/// The motor unknowns are eliminated first, x_m = J_mm⁻¹ (b_m - J_mr x_r), leaving the
/// condensed rigid matrix J_rr - J_rm J_mm⁻¹ J_mr for `B`. The correction only touches the F2
/// rows in the columns of q_i and v_i, so the rigid pattern (-I block, zero block) survives and
/// `B` keeps its block elimination (or falls back to its dense LU as for the rigid matrix).
/// J_mm = [c_j I, -I; ∂τ_c/∂δ, c_j J_m + ∂τ_c/∂δ̇] is invertible for c_j > 0 (its 2 × 2 blocks
/// per drive have determinant c_j² J_m + c_j ∂τ_c/∂δ̇ + ∂τ_c/∂δ > 0).
#[derive(Clone, Debug)]
pub struct GearBlockLu<B, const NR: usize, const N: usize> {
    rigid: B,
    jrr: nalgebra::SMatrix<f64, NR, NR>,
    jrm: nalgebra::SMatrix<f64, NR, 4>,
    /// J_mm⁻¹ J_mr.
    g: nalgebra::SMatrix<f64, 4, NR>,
    mm_inv: nalgebra::Matrix4<f64>,
    ok: bool,
}

/// [`GearBlockLu`] for the GGL DAE with gear play (16 unknowns).
pub type GglGearLu = GearBlockLu<GglBlockLu, 12, 16>;
/// [`GearBlockLu`] for the index-1 DAE with gear play (14 unknowns).
pub type Index1GearLu = GearBlockLu<Index1BlockLu, 10, 14>;

impl<B: DirectSolver, const NR: usize, const N: usize> Default for GearBlockLu<B, NR, N> {
    fn default() -> Self {
        assert!(N == NR + 4 && B::N == NR, "GearBlockLu<B, NR, N> needs N = NR + 4 = B::N + 4");
        GearBlockLu {
            rigid: B::default(),
            jrr: nalgebra::SMatrix::zeros(),
            jrm: nalgebra::SMatrix::zeros(),
            g: nalgebra::SMatrix::zeros(),
            mm_inv: nalgebra::Matrix4::zeros(),
            ok: false,
        }
    }
}

impl<B: DirectSolver, const NR: usize, const N: usize> GearBlockLu<B, NR, N> {
    /// The solver of the condensed rigid matrix.
    pub fn rigid(&self) -> &B {
        &self.rigid
    }
}

impl<B: DirectSolver, const NR: usize, const N: usize> DirectSolver for GearBlockLu<B, NR, N> {
    const N: usize = N;

    fn factor(&mut self, data: &[f64]) -> bool {
        let at = |i: usize, j: usize| data[j * N + i];
        let mut jmr = nalgebra::SMatrix::<f64, 4, NR>::zeros();
        let mut jmm = nalgebra::Matrix4::zeros();
        for j in 0..N {
            for i in 0..N {
                match (i < NR, j < NR) {
                    (true, true) => self.jrr[(i, j)] = at(i, j),
                    (true, false) => self.jrm[(i, j - NR)] = at(i, j),
                    (false, true) => jmr[(i - NR, j)] = at(i, j),
                    (false, false) => jmm[(i - NR, j - NR)] = at(i, j),
                }
            }
        }
        self.ok = false;
        let Some(mm_inv) = jmm.try_inverse() else { return false };
        self.mm_inv = mm_inv;
        self.g = mm_inv * jmr;
        self.jrr -= self.jrm * self.g;
        self.ok = self.rigid.factor(self.jrr.as_slice());
        self.ok
    }

    fn solve(&self, x: &mut [f64]) -> bool {
        if !self.ok {
            return false;
        }
        let bm = nalgebra::Vector4::from_column_slice(&x[NR..N]);
        let mb = self.mm_inv * bm;
        let br = nalgebra::SVector::<f64, NR>::from_column_slice(&x[..NR]) - self.jrm * mb;
        x[..NR].copy_from_slice(br.as_slice());
        if !self.rigid.solve(&mut x[..NR]) {
            return false;
        }
        let xm = mb - self.g * nalgebra::SVector::<f64, NR>::from_column_slice(&x[..NR]);
        x[NR..N].copy_from_slice(xm.as_slice());
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix with the structure and scaling of the DAE Newton matrices: A = c_j I + O(1),
    /// M = c_j (I + O(1)) + O(1), constraint blocks O(1) (-Pᵀ in F1 for the second half of z
    /// when NZ = 4), zero multiplier block.
    fn block_case<const NZ: usize, const N: usize>(seed: &mut u64, pattern: bool) -> (f64, bool) {
        let mut rnd = || {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let cj = 1e3;
        let mut a = vec![0.0; N * N];
        for j in 0..N {
            for i in 0..N {
                a[j * N + i] = match (i, j) {
                    (0..=3, 4..=7) => {
                        if i + 4 == j {
                            -1.0
                        } else {
                            0.0
                        }
                    }
                    (8.., 8..) => 0.0,
                    (0..=3, 8..) if NZ == 2 || j < 10 => 0.0,
                    (0..=3, 0..=3) => rnd() * 1e-3 + if i == j { cj } else { 0.0 },
                    (4..=7, 4..=7) => cj * (0.02 * rnd() + if i == j { 0.2 } else { 0.0 }) + rnd(),
                    _ => rnd(),
                };
            }
        }
        if !pattern {
            a[5 * N] = 0.3;
        }
        let x: Vec<f64> = (0..N).map(|_| rnd()).collect();
        let mut b = vec![0.0; N];
        for i in 0..N {
            for j in 0..N {
                b[i] += a[j * N + i] * x[j];
            }
        }
        let b0 = b.clone();
        let mut lu = BlockLu::<NZ, N>::default();
        assert!(DirectSolver::factor(&mut lu, &a));
        assert!(DirectSolver::solve(&lu, &mut b));
        // Backward error ‖J x - b‖ / (‖J‖ ‖x‖) (max norms), the measure that matters to Newton.
        let jn = (0..N).map(|i| (0..N).map(|j| a[j * N + i].abs()).sum::<f64>()).fold(0.0, f64::max);
        let xn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut res: f64 = 0.0;
        for i in 0..N {
            let r: f64 = (0..N).map(|j| a[j * N + i] * b[j]).sum::<f64>() - b0[i];
            res = res.max(r.abs());
        }
        let _ = &x;
        let mut dense = FixedLu::<N>::default();
        assert!(DirectSolver::factor(&mut dense, &a));
        let mut bd = b0.clone();
        assert!(DirectSolver::solve(&dense, &mut bd));
        let mut resd: f64 = 0.0;
        for i in 0..N {
            let r: f64 = (0..N).map(|j| a[j * N + i] * bd[j]).sum::<f64>() - b0[i];
            resd = resd.max(r.abs());
        }
        // Never much worse than the dense LU's (both are ~1e-16 here).
        assert!(res <= 4.0 * resd + 1e-15 * jn * xn, "block {res:e} vs dense {resd:e}");
        (res / (jn * xn), lu.used_dense())
    }

    #[test]
    fn block_lu_solves_structured_systems() {
        let mut seed = 7u64;
        for _ in 0..200 {
            let (e, dense) = block_case::<4, 12>(&mut seed, true);
            // Backward stable like the dense LU. (The forward error can be larger than the dense
            // LU's: the Schur complement of the index-2 structure is a difference of O(1) terms
            // that cancel to O(1/c_j). tests/plant_jacobian.rs compares both on the real DAE
            // Jacobians.)
            assert!(e < 1e-14 && !dense, "GGL blocks: backward error {e}, dense fallback {dense}");
            let (e, dense) = block_case::<2, 10>(&mut seed, true);
            assert!(e < 1e-14 && !dense, "index-1 blocks: backward error {e}, dense fallback {dense}");
            // Without the -I / zero pattern the dense LU takes over.
            let (e, dense) = block_case::<4, 12>(&mut seed, false);
            assert!(e < 1e-14 && dense, "fallback: backward error {e}, dense {dense}");
        }
    }
}
