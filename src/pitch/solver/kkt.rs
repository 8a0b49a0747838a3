//! The Newton (KKT) matrix of the barrier problem, K = B + Σ-terms, assembled and factored:
//! Woodbury on tridiagonal + low rank in Lᵖ mode, the structured pointwise Jacobian in exact
//! mode, and the dense reference assembly.
//!
//! Linear algebra: Lᵖ mode uses Woodbury on tridiagonal + low rank (O(N·m²) per iteration);
//! exact mode exploits the structure of the pointwise Jacobian (each row is α·∇q̇m(t_k) + β e_k):
//! per sensitivity row the β-parts go exactly into the tridiagonal matrix and one rank-one term
//! per active/near-active row into the Woodbury low-rank part (`factor_structured`, O(N·r²) for
//! r ≈ 250 kept rows, instead of a dense 801² assembly and Cholesky).

#![allow(clippy::needless_range_loop)] // index loops mirror the equations

use super::SolveError;
use super::lbfgs::{Lbfgs, m0_parts};
use super::linalg::{
    SmallLu, Tridiag, columns, gram_upper_t_major, padded, sub_columns, t_major, t_major_dots,
};
use crate::pitch::ocp::{StructJac, dot};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

pub(super) fn tridiag_parts(sigma: f64, sig_box: &[f64], sig_rate: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n1 = sig_box.len();
    let (mut d, mut off) = m0_parts(n1, sigma);
    for (di, s) in d.iter_mut().zip(sig_box) {
        *di += s;
    }
    for (k, &w) in sig_rate.iter().enumerate() {
        d[k] += w;
        if k > 0 {
            d[k - 1] += w;
            off[k] -= w;
        }
    }
    (d, off)
}

/// A factored Newton matrix K = B + Σ-terms, applied as K⁻¹.
pub(super) enum Factor {
    /// Woodbury on tridiagonal + low rank: K⁻¹ r = T⁻¹r − T⁻¹U cap⁻¹ Uᵀ T⁻¹ r.
    LowRank {
        t: Tridiag,
        /// U t-major (see [`t_major`]): Uᵀ T⁻¹ r in one pass.
        u_t: Vec<f64>,
        tu: Vec<Vec<f64>>,
        cap: SmallLu,
    },
    Dense(faer::linalg::solvers::Llt<f64>),
}

impl Factor {
    pub(super) fn solve(&self, r: &[f64]) -> Result<Vec<f64>, SolveError> {
        let out = match self {
            Factor::LowRank { t, u_t, tu, cap } => {
                // T⁻¹r, then the correction subtracted from it in place (Uᵀ T⁻¹r is taken first)
                let mut x = t.solve(r);
                let k = tu.len();
                if k > 0 {
                    let rhs = t_major_dots(u_t, k, &x);
                    let sol = cap.solve(&rhs);
                    sub_columns(&mut x, &sol, tu);
                }
                x
            }
            Factor::Dense(llt) => {
                let n1 = r.len();
                let rhs = Mat::<f64>::from_fn(n1, 1, |i, _| r[i]);
                let x = llt.solve(&rhs);
                crate::cpu::after_vector_kernels();
                (0..n1).map(|i| x[(i, 0)]).collect()
            }
        };
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(SolveError::Numerical(
                "Newton system gave a non-finite step".into(),
            ))
        }
    }
}

/// Lᵖ mode: K = T + W K_L Wᵀ + Jᵀ Σ J with T tridiagonal and few constraint rows (Woodbury).
pub(super) fn factor_lowrank(
    lb: &Lbfgs,
    sig_box: &[f64],
    sig_rate: &[f64],
    jac: &StructJac,
    sig_n: &[f64],
) -> Result<Factor, SolveError> {
    let (d, off) = tridiag_parts(lb.sigma, sig_box, sig_rate);
    let t = Tridiag::new(d, off);
    let (w, mid, _) = lb.compact();
    let mw = w.len();
    // U = [W, Jᵀ √Σ]; C⁻¹ = blockdiag(−Mid, I)
    let mut u: Vec<Vec<f64>> = w.to_vec();
    for (ci, &(row, a, _, _)) in jac.entries.iter().enumerate() {
        let s = sig_n[ci].sqrt() * a;
        u.push(jac.rows[row].iter().map(|v| v * s).collect());
    }
    let k = u.len();
    let n1 = sig_box.len();
    // T⁻¹U solved t-major (the layout of the product below), then as columns for `Factor::solve`
    let u_t = t_major(&u, n1);
    let mut tu_t = u_t.clone();
    t.solve_t_major(&mut tu_t, padded(k));
    let tu = columns(&tu_t, k, n1);
    let mut cap = vec![0.0; k * k];
    // u_i · T⁻¹u_jj for i ≤ jj
    let utu = gram_upper_t_major(&u_t, &tu_t, k);
    for jj in 0..k {
        for i in 0..=jj {
            let cinv = if i < mw && jj < mw {
                -mid[i * mw + jj]
            } else if i == jj {
                1.0
            } else {
                0.0
            };
            let v = cinv + utu[i * k + jj];
            cap[i * k + jj] = v;
            cap[jj * k + i] = v;
        }
    }
    let cap = SmallLu::new(k, cap);
    Ok(Factor::LowRank { t, u_t, tu, cap })
}

/// Woodbury on T + U C Uᵀ with U = [W, extra columns], C = blockdiag(−Mid⁻¹, diag(sign)).
pub(super) fn woodbury(
    t: Tridiag,
    lb: &Lbfgs,
    extra: Vec<Vec<f64>>,
    sign: &[f64],
) -> Result<Factor, SolveError> {
    let (w, mid, _) = lb.compact();
    let mw = w.len();
    let mut u: Vec<Vec<f64>> = w.to_vec();
    u.extend(extra);
    let k = u.len();
    let n1 = t.diag.len();
    let u_t = t_major(&u, n1);
    let mut tu_t = u_t.clone();
    t.solve_t_major(&mut tu_t, padded(k));
    let tu = columns(&tu_t, k, n1);
    // Uᵀ T⁻¹ U as one matrix product (one thread: the method is sequential by design)
    let um = Mat::<f64>::from_fn(n1, k, |i, c| u[c][i]);
    let tum = Mat::<f64>::from_fn(n1, k, |i, c| tu[c][i]);
    let mut g = Mat::<f64>::zeros(k, k);
    faer::linalg::matmul::matmul(
        g.as_mut(),
        faer::Accum::Replace,
        um.transpose(),
        tum.as_ref(),
        1.0,
        faer::Par::Seq,
    );
    crate::cpu::after_vector_kernels();
    let mut cap = vec![0.0; k * k];
    for i in 0..k {
        for jj in i..k {
            let cinv = if i < mw && jj < mw {
                -mid[i * mw + jj]
            } else if i == jj {
                sign[i - mw]
            } else {
                0.0
            };
            // symmetrised (T⁻¹ is symmetric)
            let v = cinv + 0.5 * (g[(i, jj)] + g[(jj, i)]);
            cap[i * k + jj] = v;
            cap[jj * k + i] = v;
        }
    }
    let cap = SmallLu::new(k, cap);
    Ok(Factor::LowRank { t, u_t, tu, cap })
}

/// Relative cut-off for the pointwise constraint rows kept in the low-rank part of exact mode's
/// Newton matrix (the rest keep only their exact tridiagonal part, see [`factor_structured`]).
pub(super) const EXACT_ROW_KEEP: f64 = 1e-7;

/// Exact mode without a dense matrix. Every pointwise constraint c has the gradient
/// w_c = α_c V_r + β_c e_i (V_r the sensitivity row ∇q̇m(t_k) or ∇(qm − q1)(t_k), e_i a torque
/// direction). Grouped by row, Σ_c σ_c w_c w_cᵀ = A_r ũ ũᵀ + [diag(D_r) − b_r b_rᵀ/A_r] with
/// A_r = Σσα², b_r = Σσαβ e_i, D_r = Σσβ² e_i e_iᵀ and ũ = V_r + b_r/A_r — exactly. The bracket is
/// positive semidefinite (Cauchy–Schwarz) and, for a grid row, lives on the two adjacent torques
/// τ_{k−1}, τ_k: it goes into the tridiagonal part T exactly (otherwise, for the release row, as
/// a negative rank-one Woodbury column). The rank-one terms A_r ũ ũᵀ of the active and
/// near-active constraints (the barrier weight σ = z/s of an inactive one is ~10⁸ times
/// smaller) go into the Woodbury low-rank part together with the L-BFGS columns; those below
/// `EXACT_ROW_KEEP` of the largest are left out — a positive semidefinite omission, so the
/// matrix stays positive definite and the step a descent direction of the barrier function,
/// which the line search checks anyway. Cost O(N·r²) for r kept rows instead of O(N³).
pub(super) fn factor_structured(
    lb: &Lbfgs,
    sig_box: &[f64],
    sig_rate: &[f64],
    jac: &StructJac,
    sig_n: &[f64],
    keep: f64,
) -> Result<Factor, SolveError> {
    let n1 = sig_box.len();
    let (mut d, mut off) = tridiag_parts(lb.sigma, sig_box, sig_rate);
    let nr = jac.rows.len();
    let mut a = vec![0.0; nr];
    let mut b: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nr];
    for (ci, &(row, al, idx, be)) in jac.entries.iter().enumerate() {
        let wgt = sig_n[ci];
        a[row] += wgt * al * al;
        if be != 0.0 {
            d[idx] += wgt * be * be;
            let v = wgt * al * be;
            match b[row].iter_mut().find(|e| e.0 == idx) {
                Some(e) => e.1 += v,
                None => b[row].push((idx, v)),
            }
        }
    }
    let mut cand: Vec<(usize, f64)> = Vec::new();
    let mut neg: Vec<Vec<f64>> = Vec::new();
    for r in 0..nr {
        if a[r] <= 0.0 {
            continue;
        }
        let br = &b[r];
        let adjacent = match br.len() {
            0 | 1 => true,
            2 => br[0].0.abs_diff(br[1].0) == 1,
            _ => false,
        };
        if adjacent {
            for &(i, v) in br {
                d[i] -= v * v / a[r];
            }
            if br.len() == 2 {
                let hi = br[0].0.max(br[1].0);
                off[hi] -= br[0].1 * br[1].1 / a[r];
            }
        } else {
            let mut col = vec![0.0; n1];
            let s = 1.0 / a[r].sqrt();
            for &(i, v) in br {
                col[i] += v * s;
            }
            neg.push(col);
        }
        // weight of the rank-one term: A ‖ũ‖²
        let mut nrm = dot(&jac.rows[r], &jac.rows[r]);
        for &(i, v) in br {
            let u = jac.rows[r].get(i).copied().unwrap_or(0.0);
            nrm += 2.0 * u * v / a[r] + v * v / (a[r] * a[r]);
        }
        cand.push((r, a[r] * nrm));
    }
    let wmax = cand.iter().fold(0.0f64, |m, c| m.max(c.1));
    let mut extra = Vec::new();
    let mut sign = Vec::new();
    for &(r, wgt) in &cand {
        if wgt < keep * wmax {
            continue;
        }
        let s = a[r].sqrt();
        let mut col: Vec<f64> = jac.rows[r].iter().map(|v| v * s).collect();
        col.resize(n1, 0.0);
        for &(i, v) in &b[r] {
            col[i] += v / s;
        }
        extra.push(col);
        sign.push(1.0);
    }
    for col in neg {
        extra.push(col);
        sign.push(-1.0);
    }
    woodbury(Tridiag::new(d, off), lb, extra, &sign)
}

/// Exact mode, the former dense assembly and Cholesky (faer), O(N³) per iteration; kept as the
/// independent reference of `factor_structured` in the unit test.
#[cfg_attr(not(test), allow(dead_code))]
pub(super) fn factor_dense(
    lb: &Lbfgs,
    sig_box: &[f64],
    sig_rate: &[f64],
    jac: &StructJac,
    sig_n: &[f64],
) -> Result<Factor, SolveError> {
    let n1 = sig_box.len();
    let (d, off) = tridiag_parts(lb.sigma, sig_box, sig_rate);
    let mut k = Mat::<f64>::zeros(n1, n1);
    for i in 0..n1 {
        k[(i, i)] = d[i];
        if i > 0 && i < n1 - 1 {
            k[(i - 1, i)] = off[i];
            k[(i, i - 1)] = off[i];
        }
    }
    // B − σM0 = −W Mid⁻¹ Wᵀ
    let (w, _, lu) = lb.compact();
    if let Some(lu) = lu {
        let m2 = w.len();
        let wm = Mat::<f64>::from_fn(n1, m2, |i, c| w[c][i]);
        let cols: Vec<Vec<f64>> = (0..m2)
            .map(|c| {
                lu.solve(
                    &(0..m2)
                        .map(|r| f64::from(u8::from(r == c)))
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        let midinv = Mat::<f64>::from_fn(m2, m2, |r, c| cols[c][r]);
        let t = &wm * &midinv;
        let corr = &t * wm.transpose();
        for jj in 0..n1 {
            for i in 0..n1 {
                k[(i, jj)] -= corr[(i, jj)];
            }
        }
    }
    // Jᵀ Σ J with rows α V_r + β e_i
    let nr = jac.rows.len();
    let mut a = vec![0.0; nr];
    for (ci, &(row, al, idx, be)) in jac.entries.iter().enumerate() {
        let wgt = sig_n[ci];
        a[row] += wgt * al * al;
        if be != 0.0 {
            let v = wgt * al * be;
            let vr = &jac.rows[row];
            for i in 0..vr.len().min(n1) {
                let t = v * vr[i];
                if t != 0.0 {
                    k[(i, idx)] += t;
                    k[(idx, i)] += t;
                }
            }
            k[(idx, idx)] += wgt * be * be;
        }
    }
    let mut used = vec![false; n1];
    for row in &jac.rows {
        for (i, v) in row.iter().enumerate() {
            if *v != 0.0 {
                used[i] = true;
            }
        }
    }
    let cols: Vec<usize> = (0..n1).filter(|&i| used[i]).collect();
    if !cols.is_empty() && nr > 0 {
        let vs = Mat::<f64>::from_fn(nr, cols.len(), |rr, c| {
            a[rr].sqrt() * jac.rows[rr].get(cols[c]).copied().unwrap_or(0.0)
        });
        let g = vs.transpose() * &vs;
        for (jj, &cj) in cols.iter().enumerate() {
            for (ii, &ci) in cols.iter().enumerate() {
                k[(ci, cj)] += g[(ii, jj)];
            }
        }
    }
    // the dense form of the L-BFGS matrix can lose definiteness to rounding: regularise if so
    let dmax = (0..n1).fold(0.0f64, |a, i| a.max(k[(i, i)].abs()));
    let mut delta = 0.0;
    for _ in 0..6 {
        if delta > 0.0 {
            for i in 0..n1 {
                k[(i, i)] += delta;
            }
        }
        let llt = k.llt(Side::Lower);
        crate::cpu::after_vector_kernels();
        if let Ok(llt) = llt {
            return Ok(Factor::Dense(llt));
        }
        delta = if delta == 0.0 {
            1e-10 * dmax
        } else {
            delta * 100.0
        };
    }
    Err(SolveError::Numerical(
        "Newton matrix not positive definite even after regularisation".into(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pitch::solver::lbfgs::synthetic_pair;

    /// The structured (tridiagonal + Woodbury) exact-mode factor solves the same system as the
    /// dense assembly when no row is dropped, on a problem with every kind of row: grid rows
    /// with power entries on two adjacent torques, a release row touching many torques, and a
    /// few L-BFGS pairs.
    #[test]
    fn structured_exact_factor_matches_dense() {
        let n = 40;
        let n1 = n + 1;
        let f = |i: usize, a: f64| ((i as f64) * a).sin();
        let mut lb = Lbfgs::new(4, 0.7);
        for p in 0..4 {
            let (s, y) = synthetic_pair(n1, p, f);
            lb.update(s, y);
        }
        assert!(lb.compact().2.is_some());
        let sig_box: Vec<f64> = (0..n1).map(|i| 0.1 + f(i, 1.3).abs()).collect();
        let sig_rate: Vec<f64> = (0..n).map(|i| 0.05 + f(i, 0.9).abs()).collect();
        // rows: causal sensitivity rows for k = 1..10, then a "release" row
        let mut rows = Vec::new();
        for k in 1..=11usize {
            rows.push(
                (0..n1)
                    .map(|c| if c < k { f(c + k, 0.21) } else { 0.0 })
                    .collect(),
            );
        }
        let mut entries = Vec::new();
        for k in 1..=10usize {
            entries.push((k - 1, 0.8, 0, 0.0));
            entries.push((k - 1, -0.3, k - 1, 0.5));
            entries.push((k - 1, 0.4, k, -0.7));
        }
        for k in 11..n {
            entries.push((10, 0.6, k, 0.2 + 0.01 * k as f64));
        }
        let jac = StructJac {
            rows,
            entries,
            sens: None,
        };
        let sig_n: Vec<f64> = (0..jac.entries.len())
            .map(|c| 0.3 + f(c, 2.1).abs())
            .collect();
        let dense = factor_dense(&lb, &sig_box, &sig_rate, &jac, &sig_n).unwrap();
        let st = factor_structured(&lb, &sig_box, &sig_rate, &jac, &sig_n, 0.0).unwrap();
        let r: Vec<f64> = (0..n1).map(|i| f(i, 0.57) + 0.1).collect();
        let a = dense.solve(&r).unwrap();
        let b = st.solve(&r).unwrap();
        let err = a
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            err < 1e-9 * scale,
            "structured vs dense: {err} (scale {scale})"
        );
    }
}
