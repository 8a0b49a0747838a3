//! Every class of broken bat profile gives an error naming the file, the key, the line and the
//! value (issue 2 §1).
use std::path::Path;
use swinglab::bat::BatProfile;

fn base() -> &'static str {
    swinglab::bat::SHIPPED
        .iter()
        .find(|(n, _)| *n == "copper-tube")
        .map(|(_, t)| *t)
        .expect("copper-tube shipped")
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(needle))
        .map(|i| i + 1)
        .unwrap_or_else(|| panic!("{needle} not in text"))
}

fn replace_line(text: &str, starts: &str, new: &str) -> String {
    let mut done = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if !done && l.trim_start().starts_with(starts) {
                done = true;
                new.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(done, "no line starting with {starts}");
    out.join("\n") + "\n"
}

fn err(text: &str) -> (swinglab::profile::ProfileError, String) {
    let e = BatProfile::from_toml(text, Path::new("bad/copper.toml")).expect_err("must fail");
    let s = e.to_string();
    assert!(
        s.starts_with("bad/copper.toml:"),
        "file and line first: {s}"
    );
    (e, s)
}

#[test]
fn shipped_profiles_all_load() {
    for (name, text) in swinglab::bat::SHIPPED {
        let p = BatProfile::from_toml(text, Path::new(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(&p.name, name);
        assert!(
            (p.range_length_m - 0.3).abs() < 1e-12,
            "{name}: the paper's 0.3 m range"
        );
    }
}

#[test]
fn missing_key() {
    let t = replace_line(base(), "youngs_modulus_pa", "");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("bat.youngs_modulus_pa"), "{s}");
    assert_eq!(e.line, Some(line_of(&t, "[bat]")), "{s}");
    assert!(s.contains("missing"), "{s}");
}

#[test]
fn unknown_key_typo() {
    let t = replace_line(base(), "length_m = 0.75", "lenght_m = 0.75");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("bat.lenght_m"), "{s}");
    assert_eq!(e.line, Some(line_of(&t, "lenght_m")), "{s}");
    assert_eq!(e.value.as_deref(), Some("0.75"), "{s}");
    assert!(s.contains("unknown field"), "{s}");
}

#[test]
fn wrong_type() {
    let t = replace_line(base(), "density_kg_m3", "density_kg_m3 = \"heavy\"");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("bat.density_kg_m3"), "{s}");
    assert_eq!(e.line, Some(line_of(&t, "density_kg_m3")), "{s}");
    assert_eq!(e.value.as_deref(), Some("\"heavy\""), "{s}");
    assert!(s.contains("invalid type"), "{s}");
}

#[test]
fn nan_value() {
    let t = replace_line(base(), "stiffness_nm_per_rad", "stiffness_nm_per_rad = nan");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("joint.stiffness_nm_per_rad"), "{s}");
    assert_eq!(e.line, Some(line_of(&t, "stiffness_nm_per_rad")), "{s}");
    assert_eq!(e.value.as_deref(), Some("nan"), "{s}");
    assert!(
        s.contains("expected 10 ≤ stiffness_nm_per_rad ≤ 1e7 N·m/rad ("),
        "{s}"
    );
}

#[test]
fn non_positive_length_modulus_density() {
    for (key, line_start, new) in [
        ("bat.length_m", "length_m = 0.75", "length_m = 0.0"),
        (
            "bat.youngs_modulus_pa",
            "youngs_modulus_pa",
            "youngs_modulus_pa = -117e9",
        ),
        ("bat.density_kg_m3", "density_kg_m3", "density_kg_m3 = 0"),
    ] {
        let t = replace_line(base(), line_start, new);
        let (e, s) = err(&t);
        assert_eq!(e.key.as_deref(), Some(key), "{s}");
        assert_eq!(e.line, Some(line_of(&t, new)), "{s}");
        let v: f64 = e
            .value
            .as_deref()
            .and_then(|v| v.parse().ok())
            .expect("value");
        assert!(v <= 0.0, "{s}");
        let leaf = key.rsplit('.').next().unwrap();
        assert!(s.contains(&format!(" ≤ {leaf} ≤ ")), "{s}");
    }
}

#[test]
fn inner_diameter_not_below_outer() {
    let t = replace_line(base(), "inner_diameter_m", "inner_diameter_m = 0.02");
    let (e, s) = err(&t);
    assert_eq!(
        e.key.as_deref(),
        Some("bat.section.inner_diameter_m"),
        "{s}"
    );
    assert_eq!(e.line, Some(line_of(&t, "inner_diameter_m")), "{s}");
    assert_eq!(e.value.as_deref(), Some("0.02"), "{s}");
    assert!(
        s.contains(
            "expected 0 ≤ inner_diameter_m ≤ 0.0198 m (0 for solid; below diameter_m = 0.02 m"
        ),
        "{s}"
    );
}

fn baseball() -> &'static str {
    swinglab::bat::SHIPPED
        .iter()
        .find(|(n, _)| *n == "baseball-bat")
        .map(|(_, t)| *t)
        .expect("baseball-bat shipped")
}

#[test]
fn stations_not_increasing() {
    // Move station 3 behind station 2.
    let text = baseball();
    let mut count = 0;
    let mut target_line = 0;
    let out: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if l.starts_with("x_m") {
                count += 1;
                if count == 4 {
                    target_line = i + 1;
                    return "x_m = 0.01".to_string();
                }
            }
            l.to_string()
        })
        .collect();
    let t = out.join("\n");
    let e = BatProfile::from_toml(&t, Path::new("bad/bb.toml")).expect_err("must fail");
    let s = e.to_string();
    assert_eq!(e.key.as_deref(), Some("bat.stations[3].x_m"), "{s}");
    assert_eq!(e.line, Some(target_line), "{s}");
    assert_eq!(e.value.as_deref(), Some("0.01"), "{s}");
    assert!(s.starts_with(&format!("bad/bb.toml:{target_line}:")), "{s}");
    assert!(s.contains("increasing"), "{s}");
}

#[test]
fn station_inner_not_below_outer() {
    let text = baseball();
    let mut done = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if !done && l.starts_with("inner_diameter_m") {
                done = true;
                return "inner_diameter_m = 0.06".to_string();
            }
            l.to_string()
        })
        .collect();
    let e = BatProfile::from_toml(&out.join("\n"), Path::new("bb.toml")).expect_err("must fail");
    assert_eq!(e.key.as_deref(), Some("bat.stations[0].inner_diameter_m"));
    assert!(
        e.to_string().contains("below outer_diameter_m = 0.0571 m"),
        "{e}"
    );
}

#[test]
fn unknown_shape_and_missing_size() {
    let t = replace_line(base(), "shape", "shape = \"hexagon\"");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("bat.section.shape"), "{s}");
    assert_eq!(e.value.as_deref(), Some("\"hexagon\""), "{s}");
    let t = replace_line(base(), "shape", "shape = \"rectangle\"");
    let (_, s) = err(&t);
    assert!(s.contains("bat.section"), "{s}");
}

#[test]
fn unknown_table_is_an_error() {
    let t = format!("{}\n[sensr]\nrate_hz = 1000.0\n", base());
    let (e, s) = err(&t);
    assert!(s.contains("unknown field") && s.contains("sensr"), "{s}");
    assert!(e.line.is_some(), "{s}");
}

#[test]
fn range_beyond_the_tip() {
    let t = replace_line(base(), "start_m", "start_m = 0.6");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("range.start_m"), "{s}");
    assert!(
        s.contains("expected 0 ≤ start_m ≤ 0.45 m") && s.contains("bat.length_m = 0.75 m"),
        "{s}"
    );
}

#[test]
fn load_names_missing_file() {
    let e = BatProfile::load(Path::new("/nonexistent/bat.toml")).expect_err("must fail");
    assert!(e.to_string().contains("/nonexistent/bat.toml"));
}

#[test]
fn features_table_is_validated() {
    let t = replace_line(base(), "amplitude = ", "amplitude = \"rms\"");
    let (e, s) = err(&t);
    assert_eq!(e.key.as_deref(), Some("features.amplitude"), "{s}");
    assert_eq!(e.value.as_deref(), Some("\"rms\""), "{s}");
    assert!(s.contains("\"energy\" or \"peak\""), "{s}");
    // The Fig. 3 impulse normalisation only makes sense for the impulsive model.
    let t = replace_line(
        base(),
        "contact = ",
        "contact = \"spring-dashpot\"\nimpulse_moment_nm_s = 10.0",
    );
    let (e, s) = err(&t);
    assert_eq!(
        e.key.as_deref(),
        Some("features.impulse_moment_nm_s"),
        "{s}"
    );
    assert!(s.contains("impulsive"), "{s}");
    // An analytic model of a non-uniform bat is refused.
    let t = baseball().replace("model = \"fe\"", "model = \"analytic\"");
    let e = BatProfile::from_toml(&t, Path::new("bb.toml")).expect_err("must fail");
    assert_eq!(e.key.as_deref(), Some("features.model"), "{e}");
}

/// A second-moment override far from its section's own value (here 5000×) is a typo: refused
/// at its key; the paper's 2× (polar for area moment, ERRATA 2) loads.
#[test]
fn a_second_moment_override_far_from_its_section_is_refused() {
    let own = {
        let p = BatProfile::from_toml(base(), Path::new("c.toml")).unwrap();
        p.bat.section_at(0.0).1
    };
    let with =
        |i: f64| base().replacen("[bat]\n", &format!("[bat]\nsecond_moment_m4 = {i:e}\n"), 1);
    let text = with(5000.0 * own);
    let (e, s) = err(&text);
    assert_eq!(e.key.as_deref(), Some("bat.second_moment_m4"), "{s}");
    assert_eq!(e.line, Some(line_of(&text, "second_moment_m4")), "{s}");
    assert!(s.contains("expected an override within a factor 4"), "{s}");
    assert!(s.contains("found 5000× it"), "{s}");
    BatProfile::from_toml(&with(2.0 * own), Path::new("c.toml")).unwrap();
    assert!(BatProfile::from_toml(&with(own / 5.0), Path::new("c.toml")).is_err());
}
