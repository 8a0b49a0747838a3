//! Finite-element modes of any bat (eq. 6 with EI(x), ρA(x)): Euler–Bernoulli beam elements
//! with Hermite-cubic shape functions (two DOFs per node: deflection w and slope θ = w').
//!
//! Element matrices are integrated with 5-point Gauss quadrature of the actual EI(x) and
//! ρA(x) (exact for a linearly tapered tube: ρA is quadratic, EI quartic in x). The mesh puts a
//! node at every station and distributes the elements over the station intervals in
//! proportion to their length.
//!
//! Supports: the joint (w(0) = 0, the w₀ DOF removed, and the rotational spring γ added to
//! K at θ₀: the ERRATA 1 restoring sign follows automatically from the energy ½γθ₀²), or
//! free–free (no constraint; the two rigid-body modes with ω ≈ 0 are dropped).
//!
//! Generalised symmetric eigenproblem K φ = ω² M φ, dense, with faer (a 100-element mesh has
//! 200 DOFs). **Reduction.** TRAPS.md suggests the Cholesky factor of M (A = L⁻¹ K L⁻ᵀ). We
//! tried it: a dense symmetric eigensolver is accurate to ≈ n·eps·‖A‖ in absolute terms, and
//! ‖A‖ = ω_max² ≈ 10¹⁶ s⁻² on a 100-element mesh, which swamps ω₁² ≈ 750 s⁻² of the joint
//! rotation mode (measured on wood-1m: f1 = 3.38 Hz instead of 4.35 Hz at 100 elements, 0 Hz at
//! 200; fine at ≤ 50 elements). So the pencil is reduced with the Cholesky factor of the
//! (shifted) stiffness instead, Kσ = K + σM = R Rᵀ, B = R⁻¹ M R⁻ᵀ, whose eigenvalues
//! μ = 1/(ω² + σ) put the low modes at the top of the spectrum, where the same absolute error
//! is relative to them (shift-invert, as in Lanczos codes). The slope DOFs are also scaled by
//! the element length so both DOF blocks of M and K are of similar magnitude.

use super::modal::{GAUSS5, Mode, Shape};
use super::profile::BatGeometry;
use faer::{Mat, Par, Side};

/// Boundary conditions of the FE model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FeSupport {
    /// w(0) = 0 plus a rotational spring γ (N·m/rad).
    Joint {
        gamma_nm_per_rad: f64,
    },
    FreeFree,
}

#[derive(Debug, Clone, thiserror::Error)]
pub enum FeError {
    #[error("FE mass matrix is not positive definite (degenerate section?)")]
    MassNotPositive,
    #[error("FE eigen-decomposition failed: {0}")]
    Eigen(String),
    #[error("FE model has only {have} modes, {want} requested (use more elements)")]
    TooFewModes { have: usize, want: usize },
    #[error(
        "FE mesh of {elements} elements is over the budget of {FE_ELEMENT_BUDGET} (the dense \
         eigensolver's work grows as elements³): use fewer features.elements or stations"
    )]
    Budget { elements: usize },
}

/// Most elements of a mesh: `features.elements` (≤ 1000) plus one per station interval
/// (≤ 199) fit; the dense eigendecomposition of 1000 elements takes ≈10 s, of 2000 ≈80 s.
pub const FE_ELEMENT_BUDGET: usize = 1200;

/// Node positions: a node at every breakpoint, about `elements` elements in total.
pub fn mesh(bat: &BatGeometry, elements: usize) -> Vec<f64> {
    let bp = bat.breakpoints_m();
    let l = bat.length_m;
    let mut nodes = vec![bp[0]];
    for w in bp.windows(2) {
        let seg = w[1] - w[0];
        let n = ((seg / l * elements as f64).round() as usize).max(1);
        for k in 1..=n {
            nodes.push(w[0] + seg * k as f64 / n as f64);
        }
    }
    nodes
}

/// Global stiffness and mass matrices (2 DOFs per node, no constraints, no spring).
pub fn assemble(bat: &BatGeometry, nodes: &[f64]) -> (Mat<f64>, Mat<f64>) {
    let ndof = 2 * nodes.len();
    let mut k = Mat::<f64>::zeros(ndof, ndof);
    let mut m = Mat::<f64>::zeros(ndof, ndof);
    let e = bat.youngs_modulus_pa;
    let rho = bat.density_kg_m3;
    for el in 0..nodes.len() - 1 {
        let (x0, h) = (nodes[el], nodes[el + 1] - nodes[el]);
        let mut ke = [[0.0; 4]; 4];
        let mut me = [[0.0; 4]; 4];
        for (t, w) in GAUSS5 {
            let (a, i) = bat.section_at(x0 + t * h);
            let (t2, t3) = (t * t, t * t * t);
            let n = [
                1.0 - 3.0 * t2 + 2.0 * t3,
                h * (t - 2.0 * t2 + t3),
                3.0 * t2 - 2.0 * t3,
                h * (t3 - t2),
            ];
            // d²N/dx² = (1/h²) d²N/dt².
            let b = [
                (-6.0 + 12.0 * t) / (h * h),
                (-4.0 + 6.0 * t) / h,
                (6.0 - 12.0 * t) / (h * h),
                (-2.0 + 6.0 * t) / h,
            ];
            for r in 0..4 {
                for c in 0..4 {
                    ke[r][c] += w * h * e * i * b[r] * b[c];
                    me[r][c] += w * h * rho * a * n[r] * n[c];
                }
            }
        }
        let base = 2 * el;
        for r in 0..4 {
            for c in 0..4 {
                k[(base + r, base + c)] += ke[r][c];
                m[(base + r, base + c)] += me[r][c];
            }
        }
    }
    (k, m)
}

/// The first `n` modes of the bat, mass-normalised, tip deflection positive.
pub fn modes(
    bat: &BatGeometry,
    support: FeSupport,
    elements: usize,
    n: usize,
) -> Result<Vec<Mode>, FeError> {
    if elements > FE_ELEMENT_BUDGET {
        return Err(FeError::Budget { elements });
    }
    let nodes = mesh(bat, elements);
    if nodes.len() - 1 > FE_ELEMENT_BUDGET {
        return Err(FeError::Budget {
            elements: nodes.len() - 1,
        });
    }
    let (mut k, m) = assemble(bat, &nodes);
    let ndof = 2 * nodes.len();
    // Free DOFs after the constraint.
    let first = match support {
        FeSupport::Joint { gamma_nm_per_rad } => {
            k[(1, 1)] += gamma_nm_per_rad;
            1
        }
        FeSupport::FreeFree => 0,
    };
    let nf = ndof - first;
    // Scale the slope DOFs by a typical element length (θ = θ̃ / h): otherwise M has entries
    // ~ρA h (w) and ~ρA h³ (θ), cond(M) ~ h⁻², and forming L⁻¹ K L⁻ᵀ loses ~eps·‖K‖/λ_min(M),
    // which wipes out the 4 Hz mode on a 100-element mesh. Scaled, both blocks are ~ρA h.
    let h_ref = bat.length_m / (nodes.len() - 1) as f64;
    let dscale = |i: usize| {
        if (i + first) % 2 == 1 {
            1.0 / h_ref
        } else {
            1.0
        }
    };
    let kr = Mat::<f64>::from_fn(nf, nf, |r, c| {
        k[(r + first, c + first)] * dscale(r) * dscale(c)
    });
    let mr = Mat::<f64>::from_fn(nf, nf, |r, c| {
        m[(r + first, c + first)] * dscale(r) * dscale(c)
    });
    // Shift-invert reduction (see module docs): Kσ = K + σM = R Rᵀ, B = R⁻¹ M R⁻ᵀ,
    // B y = μ y with μ = 1/(ω² + σ). The joint case is SPD without a shift; free–free needs one
    // (1 Hz², far below any bending mode, so the two rigid-body modes come out as μ = 1/σ).
    let sigma = match support {
        FeSupport::Joint { .. } => 0.0,
        FeSupport::FreeFree => (2.0 * std::f64::consts::PI).powi(2),
    };
    let ks = Mat::<f64>::from_fn(nf, nf, |r, c| kr[(r, c)] + sigma * mr[(r, c)]);
    let llt = ks.llt(Side::Lower).map_err(|_| FeError::MassNotPositive)?;
    let l = llt.L().to_owned();
    // B = R⁻¹ M R⁻ᵀ: X = R⁻¹ M, then B = R⁻¹ Xᵀ (M symmetric).
    let mut x = mr.clone();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        x.as_mut(),
        Par::Seq,
    );
    let mut a = x.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        a.as_mut(),
        Par::Seq,
    );
    let a = Mat::<f64>::from_fn(nf, nf, |r, c| 0.5 * (a[(r, c)] + a[(c, r)]));
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| FeError::Eigen(format!("{e:?}")));
    crate::cpu::after_vector_kernels();
    let evd = evd?;
    let s = evd.S().column_vector();
    let u = evd.U();
    let skip = match support {
        FeSupport::Joint { .. } => 0,
        FeSupport::FreeFree => 2,
    };
    if nf < skip + n {
        return Err(FeError::TooFewModes {
            have: nf.saturating_sub(skip),
            want: n,
        });
    }
    let mut out = Vec::with_capacity(n);
    // μ ascending from faer: the lowest modes are the largest μ, at the end.
    for jj in skip..skip + n {
        let j = nf - 1 - jj;
        let mu = s[j];
        if mu.is_nan() || mu <= 0.0 {
            return Err(FeError::Eigen(format!(
                "non-positive eigenvalue {mu:e} of the shift-inverted pencil"
            )));
        }
        let lam = (1.0 / mu - sigma).max(0.0);
        // φ = R⁻ᵀ y (φᵀ Kσ φ = 1, φᵀ M φ = μ): back substitution, then mass-normalise.
        let mut phi: Vec<f64> = (0..nf).map(|r| u[(r, j)]).collect();
        for r in (0..nf).rev() {
            let mut acc = phi[r];
            for c in r + 1..nf {
                acc -= l[(c, r)] * phi[c];
            }
            phi[r] = acc / l[(r, r)];
        }
        let norm = 1.0 / mu.sqrt();
        for v in phi.iter_mut() {
            *v *= norm;
        }
        let mut full = vec![0.0; ndof];
        for (r, v) in phi.iter().enumerate() {
            full[r + first] = v * dscale(r);
        }
        let tip = full[ndof - 2];
        let sign = if tip < 0.0 { -1.0 } else { 1.0 };
        let w: Vec<f64> = (0..nodes.len()).map(|i| sign * full[2 * i]).collect();
        let theta: Vec<f64> = (0..nodes.len()).map(|i| sign * full[2 * i + 1]).collect();
        out.push(Mode {
            omega_rad_s: lam.sqrt(),
            shape: Shape::Hermite {
                nodes_m: nodes.clone(),
                w,
                theta,
            },
        });
    }
    Ok(out)
}

/// ∫ρA dx, ∫ρA x dx, ∫ρA x² dx of the bat (mass, first moment and inertia about the handle
/// end), by Gauss quadrature over the FE mesh.
pub fn mass_moments(bat: &BatGeometry, elements: usize) -> (f64, f64, f64) {
    let nodes = mesh(bat, elements.max(50));
    let (mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0);
    for w in nodes.windows(2) {
        let h = w[1] - w[0];
        for (t, g) in GAUSS5 {
            let x = w[0] + t * h;
            let (a, _) = bat.section_at(x);
            let dm = g * h * bat.density_kg_m3 * a;
            m0 += dm;
            m1 += dm * x;
            m2 += dm * x * x;
        }
    }
    (m0, m1, m2)
}
