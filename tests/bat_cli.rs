//! The headless `swinglab bat` commands (issue 2 §5).
use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(args)
        .output()
        .expect("run swinglab");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json(args: &[&str]) -> serde_json::Value {
    let (ok, out, err) = run(args);
    assert!(ok, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

#[test]
fn modes_json_ascending_for_both_models() {
    for extra in [&["--analytic"][..], &["--fe"][..], &["--free-free"][..]] {
        let mut args = vec!["bat", "modes", "paper-wood-1m", "--json"];
        args.extend_from_slice(extra);
        let v = json(&args);
        let f: Vec<f64> = v["frequencies_hz"]
            .as_array()
            .expect("frequencies_hz")
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(f.len(), 10);
        assert!(f.windows(2).all(|w| w[0] < w[1]), "{extra:?}: {f:?}");
        if extra != ["--free-free"] {
            assert!(
                (f[1] - 225.0).abs() < 2.25 && (f[2] - 727.0).abs() < 7.27,
                "{f:?}"
            );
        }
    }
}

#[test]
fn modes_by_path_and_analytic_refused_for_stations() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/profiles/bats/baseball-bat.toml"
    );
    let v = json(&["bat", "modes", path, "--json", "--free-free"]);
    assert_eq!(v["model"], "fe");
    let (ok, _, err) = run(&["bat", "modes", "baseball-bat", "--analytic"]);
    assert!(!ok && err.contains("uniform"), "{err}");
}

#[test]
fn sweep_json_has_the_arrays_and_scalars() {
    let v = json(&["bat", "sweep", "paper-wood-1m", "--points", "41", "--json"]);
    for k in ["p_m", "tau_total", "tau_ratio", "jerk", "ball_speed_mps"] {
        assert_eq!(v[k].as_array().map(Vec::len), Some(41), "{k}");
    }
    let s = v["sweet_spot_m"].as_f64().unwrap();
    assert!((0.76..=0.81).contains(&s), "{s}");
    for k in ["tau_total_min_m", "ball_speed_max_m"] {
        assert!(v[k].as_f64().is_some(), "{k}");
    }
}

#[test]
fn human_tables_and_helpful_errors() {
    let (ok, out, _) = run(&["bat", "sweep", "wood-rod", "--points", "21"]);
    assert!(
        ok && out.contains("sweet spot") && out.contains("tau_ratio"),
        "{out}"
    );
    let (ok, out, _) = run(&["bat", "modes", "wood-rod"]);
    assert!(ok && out.contains("f (Hz)"), "{out}");
    let (ok, _, err) = run(&["bat", "modes", "no-such-bat"]);
    assert!(!ok && err.contains("no-such-bat"), "{err}");
}

#[test]
fn seed_is_refused_for_modal_features_and_seeds_sampled_ones() {
    let code_err = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_swinglab"))
            .args(args)
            .output()
            .expect("run swinglab");
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    // wood-rod's features are modal (the profile's default): a seed would change nothing
    for args in [
        &["bat", "sweep", "wood-rod", "--seed", "5"][..],
        &[
            "bat", "sweep", "wood-rod", "--seed", "5", "--source", "modal",
        ],
    ] {
        let (code, err) = code_err(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--seed 5 applies to `--source sampled` only"),
            "{args:?}: {err}"
        );
    }
    // with sampled features the seed is the noise's: another seed, other numbers; none, seed 1
    let sampled = |seed: Option<&str>| {
        let mut args = vec![
            "bat", "sweep", "wood-rod", "--points", "5", "--source", "sampled", "--json",
        ];
        if let Some(s) = seed {
            args.extend(["--seed", s]);
        }
        json(&args)["tau_total"].clone()
    };
    let (one, five) = (sampled(Some("1")), sampled(Some("5")));
    assert_ne!(one, five, "the seed draws the sensor noise");
    assert_eq!(sampled(None), one, "the default seed is 1");
}

#[test]
fn sweep_table_names_the_units_of_tau_total_and_jerk() {
    let (ok, out, err) = run(&["bat", "sweep", "wood-rod", "--points", "5"]);
    assert!(ok, "{err}");
    let mut lines = out.lines().skip(1);
    let header = lines.next().unwrap();
    for h in [
        "p (m)",
        "tau_total N²·m²",
        "tau_ratio",
        "jerk rad²/s⁶",
        "ball m/s",
    ] {
        assert!(header.contains(h), "{header}");
    }
    // the columns hold the JSON's numbers (τ_total and Jerk as squared amplitudes)
    let v = json(&["bat", "sweep", "wood-rod", "--points", "5", "--json"]);
    for (i, row) in lines.take(5).enumerate() {
        let cols: Vec<f64> = row.split_whitespace().map(|c| c.parse().unwrap()).collect();
        for (col, key) in [(1, "tau_total"), (3, "jerk")] {
            let want = v[key][i].as_f64().unwrap();
            assert!(
                ((cols[col] - want) / want).abs() < 1e-4,
                "{key}[{i}]: table {} json {want}",
                cols[col]
            );
        }
    }
}

/// `--cutoff-hz C` is refused exactly when `features.cutoff_hz = C` in the profile would be (at
/// load): below Nyquist, between f1 and the highest mode, the first mode above it sampled;
/// with the modal features of wood-rod too, which do not sample.
#[test]
fn cutoff_override_is_held_to_the_profile_keys_rules() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/profiles/bats/wood-rod.toml"
    ))
    .unwrap();
    assert!(
        text.trim_end().ends_with("amplitude = \"energy\""),
        "[features] is last"
    );
    // wood-rod: 5 kHz sensor (Nyquist 2500 Hz), f1 = 9.4 Hz, f7 = 1893 Hz, f8 = 2544 Hz
    for (cutoff, refused) in [
        ("100", false),
        ("1500", false),
        ("2000", true),
        ("2499", true),
        ("4000", true),
        ("5", true),
    ] {
        let path = dir.path().join(format!("cut-{cutoff}.toml"));
        std::fs::write(&path, format!("{text}cutoff_hz = {cutoff}.0\n")).unwrap();
        let (profile_ok, _, profile_err) =
            run(&["bat", "sweep", path.to_str().unwrap(), "--points", "5"]);
        let (cli_ok, _, cli_err) = run(&[
            "bat",
            "sweep",
            "wood-rod",
            "--points",
            "5",
            "--cutoff-hz",
            cutoff,
        ]);
        assert_eq!(profile_ok, !refused, "profile {cutoff}: {profile_err}");
        assert_eq!(cli_ok, !refused, "--cutoff-hz {cutoff}: {cli_err}");
        if refused {
            assert!(
                cli_err.contains(&format!("--cutoff-hz {cutoff}: expected")),
                "{cli_err}"
            );
        }
    }
    let (_, _, err) = run(&["bat", "sweep", "wood-rod", "--cutoff-hz", "4000"]);
    assert!(
        err.contains("below the sensor's Nyquist frequency, sensor.rate_hz / 2 = 2500 Hz"),
        "{err}"
    );
}
