//! Sweet spots, impacts and the rig (issue 2 §3–§5, "Must show").
use swinglab::bat::impact::{self, ContactParams, ModalPoint};
use swinglab::bat::profile::{BallSettings, FeatureSource};
use swinglab::bat::{BatProfile, Rig, shipped};

fn profile(name: &str) -> BatProfile {
    shipped(name).expect("shipped").expect("valid")
}

fn sweep(name: &str, points: usize) -> swinglab::bat::Sweep {
    Rig::new(&profile(name))
        .unwrap()
        .sweep(points, FeatureSource::Modal, 1)
        .unwrap()
}

#[test]
fn paper_wood_sweet_spot() {
    // Sec. III: τ_ratio peaks at p = 0.78 m; ERRATA 3: 0.78–0.80 m with modal energies.
    let s = sweep("paper-wood-1m", 101);
    assert!(
        (0.76..=0.81).contains(&s.sweet_spot_m),
        "{}",
        s.sweet_spot_m
    );
    // ERRATA 4: the τ_total minimum sits a few cm toward the handle (paper Fig. 3: same place).
    let d = s.sweet_spot_m - s.tau_total_min_m;
    assert!(
        (0.01..=0.10).contains(&d),
        "τ_total min {} vs τ_ratio max {}",
        s.tau_total_min_m,
        s.sweet_spot_m
    );
}

#[test]
fn wood_1m_sweet_spot_close_to_paper_wood() {
    // ERRATA 2: the second moment hardly moves the nodes (γl/EI is small).
    let a = sweep("paper-wood-1m", 101).sweet_spot_m;
    let b = sweep("wood-1m", 101).sweet_spot_m;
    assert!((a - b).abs() < 0.01, "{a} vs {b}");
}

#[test]
fn fig4_bats_ratio_max_and_total_min_inside_their_range() {
    for name in [
        "fig4-copper-1m",
        "fig4-semicircle-wood",
        "fig4-square-aluminium",
    ] {
        let p = profile(name);
        let s = Rig::new(&p)
            .unwrap()
            .sweep(101, FeatureSource::Modal, 1)
            .unwrap();
        let (lo, hi) = (p.range_start_m, p.range_start_m + p.range_length_m);
        assert!(
            s.sweet_spot_m > lo && s.sweet_spot_m < hi,
            "{name}: {}",
            s.sweet_spot_m
        );
        assert!(
            s.tau_total_min_m > lo && s.tau_total_min_m < hi,
            "{name}: {}",
            s.tau_total_min_m
        );
        // Both between the nodes of modes 2 and 3 near the tip, τ_total a few % of l inboard.
        let l = p.bat.length_m;
        assert!(
            s.sweet_spot_m / l > 0.72 && s.sweet_spot_m / l < 0.86,
            "{name}"
        );
        let d = (s.sweet_spot_m - s.tau_total_min_m) / l;
        assert!((0.0..0.12).contains(&d), "{name}: {d}");
    }
}

#[test]
fn wood_rod_ball_speed_peak_near_the_paper() {
    // Paper Fig. 6A: the ball speed peaked 0.70 m from the handle (2 cm test grid). Our model
    // (tennis ball, 5 ms contact, equal-energy swing) peaks at ≈ 0.65 m. The rig's unknowns move
    // it: robot inertia gradient 0–4 kg·m and swing radius 0.3–0.6 m give 0.61–0.69 m (measured
    // with `bat sweep` on edited profiles). Band: [0.60, 0.78] m, i.e. that spread plus the
    // paper's 2 cm grid and hit-to-hit noise on the high side.
    let s = sweep("wood-rod", 101);
    assert!(
        (0.62..=0.78).contains(&s.ball_speed_max_m),
        "{}",
        s.ball_speed_max_m
    );
    // The peak is an interior maximum, not the tip (where the bat is fastest).
    let tip = *s.ball_speed_mps.last().unwrap();
    let best = s.ball_speed_mps.iter().cloned().fold(0.0, f64::max);
    assert!(best > tip * 1.02, "peak {best} vs tip {tip}");
    // And the bat is faster at the tip than at the peak (paper: ball speed is not bat speed).
    let i = s.ball_speed_mps.iter().position(|v| *v == best).unwrap();
    assert!(s.bat_speed_mps.last().unwrap() > &s.bat_speed_mps[i]);
}

#[test]
fn robot_bats_sweet_spot_inside_their_range() {
    for name in ["wood-rod", "copper-tube", "baseball-bat"] {
        let p = profile(name);
        let s = Rig::new(&p)
            .unwrap()
            .sweep(61, FeatureSource::Modal, 1)
            .unwrap();
        let (lo, hi) = (p.range_start_m, p.range_start_m + p.range_length_m);
        assert!(
            s.sweet_spot_m > lo && s.sweet_spot_m < hi,
            "{name}: {}",
            s.sweet_spot_m
        );
        assert!(
            s.ball_speed_max_m > lo && s.ball_speed_max_m <= hi + 1e-9,
            "{name}: {}",
            s.ball_speed_max_m
        );
    }
}

#[test]
fn baseball_bat_sweet_spot_where_players_and_modal_tests_put_it() {
    // The barrel-side node of mode 1 of wood bats is 13–18 cm from the barrel end (Russell's
    // modal tests: 5–7 in), the batters' sweet spot 15–18 cm. The τ_ratio maximum and the
    // ball-speed maximum of the shipped profile lie in that band (both ≈ 0.17 m).
    let p = profile("baseball-bat");
    let s = sweep("baseball-bat", 101);
    for (what, x) in [
        ("tau_ratio max", s.sweet_spot_m),
        ("ball speed max", s.ball_speed_max_m),
    ] {
        let from_end = p.bat.length_m - x;
        assert!(
            (0.13..=0.18).contains(&from_end),
            "{what} {from_end} m from the barrel end"
        );
    }
}

fn ball() -> BallSettings {
    BallSettings {
        mass_kg: 0.145,
        radius_m: 0.0366,
        restitution: 0.55,
        contact_time_s: 1e-3,
    }
}

#[test]
fn contact_against_a_rigid_wall_reproduces_restitution_and_duration() {
    // A bat whose only mode has a vanishing mobility at p is an immovable wall moving at V:
    // the ball leaves at (1 + e) V after the rigid-wall contact time.
    let c = ContactParams::from_ball(&ball());
    let omega = [2.0 * std::f64::consts::PI * 5.0];
    let sigma = [1e-6];
    let mp = ModalPoint {
        omega_rad_s: &omega,
        sigma_p: &sigma,
        damping_ratio: 0.0,
    };
    let r = impact::spring_dashpot(&mp, &c, 2.0, false);
    assert!(
        (r.ball_speed_mps - 1.55 * 2.0).abs() < 2e-3,
        "{}",
        r.ball_speed_mps
    );
    assert!(
        (r.contact_duration_s - 1e-3).abs() < 1e-5,
        "{}",
        r.contact_duration_s
    );
}

#[test]
fn contact_with_a_free_rigid_mass_matches_the_two_body_oscillator() {
    // One rigid mode (ω → 0) of effective mass M at p. The Kelvin–Voigt contact then acts on
    // the reduced mass μ = mM/(m+M): ζ' = ζ_c √(1 + m/M), ω' = √(k/μ), so the restitution is
    // e' = exp(−ζ'π/√(1−ζ'²)) and the exit speed u = (1 + e') V / (1 + m/M); the contact lasts
    // π/(ω'√(1−ζ'²)). Closed form, independent of the integrator.
    let b = ball();
    let c = ContactParams::from_ball(&b);
    let m_eff: f64 = 0.5;
    let omega = [1e-3];
    let sigma = [1.0 / m_eff.sqrt()];
    let mp = ModalPoint {
        omega_rad_s: &omega,
        sigma_p: &sigma,
        damping_ratio: 0.0,
    };
    let r = impact::spring_dashpot(&mp, &c, 2.0, false);
    let ratio = b.mass_kg / m_eff;
    let zeta_c = c.damping_ns_per_m / (2.0 * (c.stiffness_n_per_m * b.mass_kg).sqrt());
    let zeta = zeta_c * (1.0 + ratio).sqrt();
    let e = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    let want = (1.0 + e) * 2.0 / (1.0 + ratio);
    assert!(
        (r.ball_speed_mps - want).abs() / want < 2e-3,
        "{} vs {want}",
        r.ball_speed_mps
    );
    let mu = b.mass_kg * m_eff / (b.mass_kg + m_eff);
    let w = (c.stiffness_n_per_m / mu).sqrt();
    let t = std::f64::consts::PI / (w * (1.0 - zeta * zeta).sqrt());
    assert!(
        (r.contact_duration_s - t).abs() / t < 1e-2,
        "{} vs {t}",
        r.contact_duration_s
    );
    // Momentum: the ball's gain equals the mode's loss (mass-normalised: M q̇ σ).
    let bat_momentum_change = r.qdot[0] * sigma[0] * m_eff;
    assert!((bat_momentum_change + r.impulse_ns).abs() < 1e-3 * r.impulse_ns);
    // The impulsive model: J = (1+e) m V / (1 + m/M) with the rigid-wall e.
    let i = impact::impulsive(&mp, &[true], &b, 2.0);
    let want_i = (1.0 + b.restitution) * 2.0 / (1.0 + ratio);
    assert!((i.ball_speed_mps - want_i).abs() / want_i < 1e-12);
}

#[test]
fn vibration_costs_ball_speed_off_the_sweet_spot() {
    // Same bat speed at p: the exit speed over the rigid-body prediction (mode 1 only) is
    // higher at the sweet spot than at the tip, where mode 2 takes energy.
    let p = profile("wood-rod");
    let rig = Rig::new(&p).unwrap();
    let s = rig.sweep(61, FeatureSource::Modal, 1).unwrap();
    let eff = |pm: f64| {
        let w = 1.0 / (p.swing.swing_radius_m + pm); // bat speed 1 m/s at p
        let h = rig.modal_hit(pm, w);
        let sigma1 = rig.modes[0].shape.value(pm);
        let rigid = (1.0 + p.ball.restitution) / (1.0 + p.ball.mass_kg * sigma1 * sigma1);
        h.ball_speed_mps / rigid
    };
    assert!(
        eff(s.sweet_spot_m) > eff(p.bat.length_m) + 0.01,
        "{} vs {}",
        eff(s.sweet_spot_m),
        eff(p.bat.length_m)
    );
}

#[test]
fn hits_are_deterministic_for_a_seeded_rng_and_noise_differs_between_seeds() {
    let p = profile("wood-rod");
    let rig = Rig::new(&p).unwrap();
    let mk = |seed| {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        rig.hit(0.7, 1.5, &p.sensor, &mut rng)
    };
    let (a, b, c) = (mk(3), mk(3), mk(4));
    assert_eq!(a.signals, b.signals);
    assert_ne!(a.signals.torque_nm, c.signals.torque_nm);
    assert_eq!(a.signals.rate_hz, p.sensor.rate_hz);
    assert!(a.signals.t0_s < 0.0);
    assert!((a.bat_speed_mps - 1.5 * (p.swing.swing_radius_m + 0.7)).abs() < 1e-12);
    assert!(a.ball_speed_mps > 0.0 && a.ball_speed_mps < 2.0 * a.bat_speed_mps);
}

#[test]
fn sampled_features_track_the_modal_ones() {
    // Through the 5 kHz sensor (noise on), the τ_ratio maximum of the wooden rod stays within
    // 2 cm of the noise-free modal one.
    let p = profile("wood-rod");
    let rig = Rig::new(&p).unwrap();
    let m = rig.sweep(61, FeatureSource::Modal, 1).unwrap().sweet_spot_m;
    let s = rig
        .sweep(61, FeatureSource::Sampled, 1)
        .unwrap()
        .sweet_spot_m;
    assert!((m - s).abs() < 0.02, "modal {m} vs sampled {s}");
}

#[test]
fn a_1khz_sensor_narrows_the_ratio_peak_onto_the_mode_2_node() {
    // ERRATA 7: with 1 kHz samples (anti-aliasing on) the 727 Hz mode of paper-wood-1m is gone,
    // the high band is mode 2 alone, and τ_ratio becomes a narrow peak at the node of mode 2.
    let p = profile("paper-wood-1m");
    let node2 = swinglab::bat::modal::nodes_of(&Rig::new(&p).unwrap().modes[1].shape, 1.0)[0];
    let run = |rate: f64| {
        let mut rig = Rig::new(&p).unwrap();
        rig.sensor.rate_hz = rate;
        rig.sensor.anti_aliasing = true;
        let s = rig.sweep(61, FeatureSource::Sampled, 1).unwrap();
        let mx = s.tau_ratio.iter().cloned().fold(0.0, f64::max);
        let width =
            s.tau_ratio.iter().filter(|v| **v > 0.5 * mx).count() as f64 * (s.p_m[1] - s.p_m[0]);
        (s.sweet_spot_m, width)
    };
    let (slow_spot, slow_width) = run(1000.0);
    let (fast_spot, fast_width) = run(5000.0);
    assert!(
        (slow_spot - node2).abs() < 0.01,
        "1 kHz peak {slow_spot} vs node {node2}"
    );
    assert!(
        slow_width < 0.85 * fast_width,
        "half-widths {slow_width} vs {fast_width}"
    );
    assert!(fast_spot > slow_spot, "{fast_spot} vs {slow_spot}");
}

#[test]
fn cutoff_defaults_between_f1_and_f2_and_can_be_set() {
    for name in ["wood-rod", "copper-tube", "paper-wood-1m"] {
        let mut rig = Rig::new(&profile(name)).unwrap();
        let f = rig.frequencies_hz().to_vec();
        assert!(rig.cutoff_hz() > f[0] && rig.cutoff_hz() < f[1], "{name}");
        rig.set_cutoff_hz(125.0);
        assert_eq!(rig.cutoff_hz(), 125.0);
    }
    // ERRATA 6: f2 of the rod and the tube is below 125 Hz.
    assert!(Rig::new(&profile("wood-rod")).unwrap().frequencies_hz()[1] < 125.0);
    assert!(Rig::new(&profile("copper-tube")).unwrap().frequencies_hz()[1] < 125.0);
}

#[test]
fn bat_mass_moments_of_a_uniform_rod() {
    let p = profile("wood-rod");
    let rig = Rig::new(&p).unwrap();
    let m = 700.0 * 0.03 * 0.02 * 0.9;
    assert!((rig.bat_mass_kg() - m).abs() < 1e-9);
    assert!((rig.bat_first_moment_kg_m() - m * 0.45).abs() < 1e-9);
    assert!((rig.bat_inertia_about_handle_kg_m2() - m * 0.81 / 3.0).abs() < 1e-9);
    // Equal energy (eq. 35): the reference velocity at x = 0, slower when more extended.
    let w0 = rig.equal_energy_joint_velocity(p.range_start_m);
    assert!((w0 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!(rig.equal_energy_joint_velocity(p.range_start_m + 0.3) < w0);
}
