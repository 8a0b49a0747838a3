//! The cost model of the iterative controller: a least-squares cubic (hitting paper, eq. 38)
//! fitted through the Moore–Penrose pseudo-inverse, and its closed-form minimum on the range.
//!
//! `x` is the impact coordinate in metres on `[0, L]` (`L` = the robot's translatory range,
//! 0.3 m in the paper), exactly as eq. (38) writes it. The unit matters only while the fit is
//! under-determined (fewer than four distinct hits): the pseudo-inverse then returns the
//! minimum-norm coefficients, and in metres that solution is close to the interpolating
//! parabola (the x³ column is the smallest), whose minimum lies inside the range for a convex
//! cost — the property the paper relies on for its first fit after three hits (Sec. IV-D).

use faer::Mat;

/// `H(x) = ζ1 x³ + ζ2 x² + ζ3 x + ζ4` — eq. (38). `zeta[0]` is ζ1.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cubic {
    pub zeta: [f64; 4],
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("need at least one hit to fit the cost model")]
    NoData,
    #[error("hit {index} has a non-finite value (x = {x}, cost = {cost})")]
    NonFinite { index: usize, x: f64, cost: f64 },
    #[error("the singular value decomposition of the fit matrix failed")]
    Svd,
}

impl Cubic {
    /// Value at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        let [a, b, c, d] = self.zeta;
        ((a * x + b) * x + c) * x + d
    }

    /// Derivative at `x`.
    pub fn slope(&self, x: f64) -> f64 {
        let [a, b, c, _] = self.zeta;
        (3.0 * a * x + 2.0 * b) * x + c
    }

    /// Least-squares fit of eq. (38) to `(x_i, H_i)` by the Moore–Penrose pseudo-inverse:
    /// `ζ = Φ⁺ H` with rows `Φ_i = [x_i³, x_i², x_i, 1]` (faer's thin SVD, zero singular values
    /// cut at faer's default tolerance `ε·max(m, n)·σ_max`). With fewer than four distinct `x`
    /// this is the minimum-norm interpolant.
    pub fn fit(x_m: &[f64], cost: &[f64]) -> Result<Self, FitError> {
        let n = x_m.len().min(cost.len());
        if n == 0 {
            return Err(FitError::NoData);
        }
        for i in 0..n {
            if !x_m[i].is_finite() || !cost[i].is_finite() {
                return Err(FitError::NonFinite {
                    index: i,
                    x: x_m[i],
                    cost: cost[i],
                });
            }
        }
        let phi = Mat::<f64>::from_fn(n, 4, |i, j| x_m[i].powi(3 - j as i32));
        let svd = phi.thin_svd().map_err(|_| FitError::Svd)?;
        let pinv = svd.pseudoinverse(); // 4 × n
        crate::cpu::after_vector_kernels();
        let mut zeta = [0.0; 4];
        for (j, z) in zeta.iter_mut().enumerate() {
            *z = (0..n).map(|i| pinv[(j, i)] * cost[i]).sum();
        }
        Ok(Cubic { zeta })
    }

    /// The minimum of the cubic on `[lo, hi]`, in closed form: the candidates are the ends and
    /// the real roots of `H'(x) = 3ζ1x² + 2ζ2x + ζ3` inside the interval; the one with the
    /// lowest `H` wins (ties to the smaller `x`, so the answer is deterministic).
    pub fn argmin_on(&self, lo: f64, hi: f64) -> f64 {
        let mut candidates = vec![lo, hi];
        let [a, b, c, _] = self.zeta;
        let (qa, qb, qc) = (3.0 * a, 2.0 * b, c);
        // Scale for deciding that the quadratic term vanishes: compare |3ζ1|·w² with the
        // other terms over the interval width w.
        let w = (hi - lo).abs().max(f64::MIN_POSITIVE);
        let scale = qa.abs() * w * w + qb.abs() * w + qc.abs();
        if scale > 0.0 {
            if qa.abs() * w * w <= 1e-12 * scale {
                // Linear derivative: H' = qb x + qc.
                if qb != 0.0 {
                    candidates.push(-qc / qb);
                }
            } else {
                let disc = qb * qb - 4.0 * qa * qc;
                if disc >= 0.0 {
                    // Numerically stable roots of the quadratic.
                    let s = disc.sqrt();
                    let q = -0.5 * (qb + qb.signum() * s);
                    if q != 0.0 {
                        candidates.push(q / qa);
                        candidates.push(qc / q);
                    } else {
                        // qb = 0 and disc = 0 ⇒ qc = 0: double root at 0.
                        candidates.push(0.0);
                    }
                }
            }
        }
        let mut best = lo;
        let mut best_h = self.eval(lo);
        for &x in &candidates {
            if x.is_finite() && x >= lo && x <= hi {
                let h = self.eval(x);
                if h < best_h || (h == best_h && x < best) {
                    best = x;
                    best_h = h;
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_cubic_from_many_points() {
        // H = 2x³ − 3x² + 0.5x + 4, sampled at 7 points: least squares is exact.
        let truth = Cubic {
            zeta: [2.0, -3.0, 0.5, 4.0],
        };
        let x: Vec<f64> = (0..7).map(|i| i as f64 * 0.05).collect();
        let h: Vec<f64> = x.iter().map(|&x| truth.eval(x)).collect();
        let fit = Cubic::fit(&x, &h).unwrap();
        for (a, b) in fit.zeta.iter().zip(truth.zeta) {
            assert!((a - b).abs() < 1e-8, "{:?}", fit.zeta);
        }
    }

    #[test]
    fn least_squares_of_noisy_line_matches_normal_equations() {
        // Four points, four unknowns: the fit interpolates. Five points on a parabola plus a
        // known perturbation: compare with the normal equations solved by hand (nalgebra).
        let x = [0.0, 0.1, 0.15, 0.2, 0.3];
        let h = [1.0, 0.2, 0.1, 0.3, 1.5];
        let fit = Cubic::fit(&x, &h).unwrap();
        let phi = nalgebra::DMatrix::from_fn(5, 4, |i, j| x[i].powi(3 - j as i32));
        let hv = nalgebra::DVector::from_row_slice(&h);
        let normal = (phi.transpose() * &phi)
            .lu()
            .solve(&(phi.transpose() * hv))
            .unwrap();
        for j in 0..4 {
            assert!(
                (fit.zeta[j] - normal[j]).abs() < 1e-6 * (1.0 + normal[j].abs()),
                "ζ{} = {} vs {}",
                j + 1,
                fit.zeta[j],
                normal[j]
            );
        }
    }

    #[test]
    fn three_points_give_the_minimum_norm_interpolant() {
        // Hits at 0, 0.1, 0.3 with costs 1, 0, 1. Hand computation: the interpolating
        // parabola q(x) = 1 + b·x + a·x² has 1 + 0.3b + 0.09a = 1 ⇒ b = −0.3a and
        // 1 + 0.1b + 0.01a = 0 ⇒ a = 50, b = −15, i.e. (ζ2, ζ3, ζ4) = (50, −15, 1). The
        // null-space cubic is n(x) = x(x − 0.1)(x − 0.3) = x³ − 0.4x² + 0.03x. The minimum-norm
        // solution q + t·n has t = −(q·n)/(n·n) with q·n = −0.4·50 + 0.03·(−15) = −20.45 and
        // n·n = 1 + 0.16 + 0.0009 = 1.1609 ⇒ t = 17.6156...
        let fit = Cubic::fit(&[0.0, 0.1, 0.3], &[1.0, 0.0, 1.0]).unwrap();
        let t = 20.45 / 1.1609;
        let expect = [t, 50.0 - 0.4 * t, -15.0 + 0.03 * t, 1.0];
        for j in 0..4 {
            assert!(
                (fit.zeta[j] - expect[j]).abs() < 1e-9 * (1.0 + expect[j].abs()),
                "{:?} vs {:?}",
                fit.zeta,
                expect
            );
        }
        // It interpolates the three hits, and its minimum lies inside the range.
        for (x, h) in [(0.0, 1.0), (0.1, 0.0), (0.3, 1.0)] {
            assert!((fit.eval(x) - h).abs() < 1e-9);
        }
        let xm = fit.argmin_on(0.0, 0.3);
        assert!(xm > 0.05 && xm < 0.2, "{xm}");
        assert!(fit.slope(xm).abs() < 1e-9);
    }

    #[test]
    fn argmin_interior_root() {
        // H = (x − 0.12)² (x + 1) ⇒ H' = (x − 0.12)(3x + 2 − 0.12): roots 0.12 and −0.6267.
        // On [0, 0.3]: H(0) = 0.0144, H(0.12) = 0, H(0.3) = 0.0421 ⇒ 0.12.
        let c = Cubic {
            zeta: [1.0, 1.0 - 0.24, 0.0144 - 0.24, 0.0144],
        };
        assert!((c.eval(0.12)).abs() < 1e-12);
        assert!((c.argmin_on(0.0, 0.3) - 0.12).abs() < 1e-12);
    }

    #[test]
    fn argmin_at_an_end_or_after_a_local_max() {
        // Decreasing line: the minimum is the right end.
        let line = Cubic {
            zeta: [0.0, 0.0, -1.0, 0.0],
        };
        assert_eq!(line.argmin_on(0.0, 0.3), 0.3);
        // H = −x³ + 0.3x²: H' = −3x² + 0.6x, roots 0 and 0.2 (a local max at 0.2, a local min
        // at 0). H(0) = 0, H(0.3) = −0.027 + 0.027 = 0 ⇒ tie, smaller x wins: 0.
        let c = Cubic {
            zeta: [-1.0, 0.3, 0.0, 0.0],
        };
        assert_eq!(c.argmin_on(0.0, 0.3), 0.0);
        // Same cubic on [0, 0.35]: H(0.35) = −0.042875 + 0.03675 < 0 ⇒ the right end.
        assert_eq!(c.argmin_on(0.0, 0.35), 0.35);
        // Pure quadratic (ζ1 = 0): H = (x − 0.07)² ⇒ 0.07.
        let q = Cubic {
            zeta: [0.0, 1.0, -0.14, 0.0049],
        };
        assert!((q.argmin_on(0.0, 0.3) - 0.07).abs() < 1e-12);
        // Constant: the left end.
        let k = Cubic {
            zeta: [0.0, 0.0, 0.0, 2.0],
        };
        assert_eq!(k.argmin_on(0.0, 0.3), 0.0);
    }

    #[test]
    fn argmin_agrees_with_a_dense_scan() {
        // Independent check over a family of cubics: no scanned point beats the closed form.
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..500 {
            let c = Cubic {
                zeta: [next() * 100.0, next() * 30.0, next() * 5.0, next()],
            };
            let xm = c.argmin_on(0.0, 0.3);
            let hm = c.eval(xm);
            for i in 0..=3000 {
                let x = 0.3 * i as f64 / 3000.0;
                assert!(c.eval(x) >= hm - 1e-12, "{:?}: {x} beats {xm}", c.zeta);
            }
        }
    }

    #[test]
    fn errors_on_empty_and_nan() {
        assert_eq!(Cubic::fit(&[], &[]), Err(FitError::NoData));
        assert!(matches!(
            Cubic::fit(&[0.0, f64::NAN], &[1.0, 2.0]),
            Err(FitError::NonFinite { index: 1, .. })
        ));
    }
}
