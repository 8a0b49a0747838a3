//! Issue 12, items 5–9: every bad value refused at the door, every computation on a budget,
//! every error naming where it is. Absurd inputs are shown to be bounded without timing
//! assertions: they are refused before any work (asserted on the error) or stop on a budget
//! (asserted on the step counter).
use std::io::Read;
use std::path::Path;
use std::process::{Command as Process, Stdio};
use swinglab::bat::impact::{self, CONTACT_STEP_BUDGET, ContactParams, ModalPoint};
use swinglab::bat::profile::{BallSettings, FeatureSource};
use swinglab::bat::{BatProfile, Rig, RigError};
use swinglab::pitch::PitcherProfile;
use swinglab::session::files::{fs_loader, load_profile};
use swinglab::session::script;
use swinglab::session::{Command, Engine, LoadedProfile, Param};

const PITCHER: &str = include_str!("../profiles/pitchers/dlr-pitcher.toml");

fn bat(name: &str) -> &'static str {
    swinglab::bat::SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .unwrap()
}

/// `text` with the first line starting with `starts` replaced by `new`.
fn with(text: &str, starts: &str, new: &str) -> String {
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

fn line_of(text: &str, starts: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(starts))
        .unwrap()
        + 1
}

fn bat_err(text: &str) -> swinglab::profile::ProfileError {
    BatProfile::from_toml(text, Path::new("x.toml")).expect_err("must be refused")
}

fn rig_err(text: &str) -> swinglab::profile::ProfileError {
    let p = BatProfile::from_toml(text, Path::new("x.toml")).expect("profile loads");
    match Rig::new(&p) {
        Err(RigError::Profile(e)) => *e,
        Err(e) => panic!("expected a profile error, got {e}"),
        Ok(_) => panic!("the rig must be refused"),
    }
}

fn engine() -> Engine {
    Engine::new(fs_loader())
}

fn run(args: &[&str], dir: Option<&Path>) -> (Option<i32>, String, String) {
    let mut c = Process::new(env!("CARGO_BIN_EXE_swinglab"));
    c.args(args).env_remove("SWINGLAB_PROFILES");
    if let Some(d) = dir {
        c.current_dir(d);
    }
    let out = c.output().expect("run swinglab");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

// ---------------------------------------------------------------------------------------------
// Item 5: allocations sized from user input
// ---------------------------------------------------------------------------------------------

#[test]
fn item5_set_rate_1e12_is_refused_when_read_and_when_run() {
    let e = Command::parse("set rate 1e12").unwrap_err();
    assert_eq!(e.column, 10);
    assert!(
        e.expected.starts_with("expected 100 ≤ rate ≤ 100000 Hz (")
            && e.expected.ends_with("found `1e12`"),
        "{}",
        e.expected
    );
    // The engine checks too (a replayed or constructed command skips the parser).
    let mut e = engine();
    e.handle(&Command::Profile("bats/wood-rod".into())).unwrap();
    let r = e.handle(&Command::Set(Param::Rate, 1e12)).unwrap_err();
    assert!(
        r.0.starts_with("set rate 1e12: expected 100 ≤ rate ≤ 100000 Hz"),
        "{r}"
    );
    // Nothing changed: a swing still records at the profile's 5 kHz.
    e.handle(&Command::Swing(1)).unwrap();
    e.wait().unwrap();
    let h = e.hitter().unwrap().hits[0].clone();
    assert_eq!(h.rate_hz, 5000.0);
}

#[test]
fn item5_rate_1e308_in_a_profile_is_refused_with_file_line_key() {
    let t = with(bat("wood-rod"), "rate_hz", "rate_hz = 1e308");
    let e = bat_err(&t);
    assert_eq!(e.key.as_deref(), Some("sensor.rate_hz"));
    assert_eq!(e.line, Some(line_of(&t, "rate_hz")));
    assert_eq!(e.value.as_deref(), Some("1e308"));
}

#[test]
fn item5_a_hit_at_the_largest_rate_and_window_is_within_the_budget_or_refused() {
    // 100 kHz with a 2 s window and 40 modes: 1.8 M fine samples × 48 work units each is over
    // the hit budget: refused when the rig is built, naming the window.
    let t = with(bat("wood-rod"), "rate_hz", "rate_hz = 100000.0");
    let t = with(
        &t,
        "contact = ",
        "contact = \"spring-dashpot\"\nwindow_s = 2.0\nmodes = 40",
    );
    let e = rig_err(&t);
    assert_eq!(e.key.as_deref(), Some("features.window_s"), "{e}");
    assert!(e.expected.contains("over the budget of 5e7"), "{e}");
    // At 5 kHz the same profile is fine, and its hit's work is what the budget assumed.
    let t = with(&t, "rate_hz", "rate_hz = 5000.0");
    let p = BatProfile::from_toml(&t, Path::new("x.toml")).unwrap();
    let rig = Rig::new(&p).unwrap();
    assert!(rig.hit_work(&p.sensor) <= swinglab::bat::rig::HIT_WORK_BUDGET);
}

// ---------------------------------------------------------------------------------------------
// Item 6: bat computations on a budget
// ---------------------------------------------------------------------------------------------

#[test]
fn item6_absurd_contact_time_and_modulus_are_refused_at_read_time() {
    for (starts, new, key) in [
        (
            "contact_time_s",
            "contact_time_s = 1e308",
            "ball.contact_time_s",
        ),
        (
            "youngs_modulus_pa",
            "youngs_modulus_pa = 1e308",
            "bat.youngs_modulus_pa",
        ),
    ] {
        let t = with(bat("wood-rod"), starts, new);
        let e = bat_err(&t);
        assert_eq!(e.key.as_deref(), Some(key), "{e}");
        assert_eq!(e.line, Some(line_of(&t, starts)), "{e}");
    }
}

#[test]
fn item6_a_contact_over_its_step_budget_is_refused_before_any_step() {
    // Within every key's range, but the stiffest bar's 40th mode (441 kHz) against a 50 ms
    // contact needs 1.4e7 RK4 steps: refused by Rig::new, naming the contact time.
    let t = with(
        bat("fig4-square-aluminium"),
        "contact_time_s",
        "contact_time_s = 0.05",
    );
    let t = with(&t, "contact = ", "contact = \"spring-dashpot\"\nmodes = 40");
    let t = with(&t, "impulse_moment_nm_s", "");
    let e = rig_err(&t);
    assert_eq!(e.key.as_deref(), Some("ball.contact_time_s"), "{e}");
    assert_eq!(e.line, Some(line_of(&t, "contact_time_s")), "{e}");
    assert!(e.expected.contains("over its budget of 1e6"), "{e}");
}

#[test]
fn item6_the_contact_loop_stops_on_its_budget() {
    // Called directly (no Rig::new check): a 1000 s contact on a 16 kHz mode stops at the
    // budget, flagged as not separated, instead of running 1e7 steps.
    let ball = BallSettings {
        mass_kg: 0.1,
        radius_m: 0.03,
        restitution: 0.5,
        contact_time_s: 1000.0,
    };
    let c = ContactParams::from_ball(&ball);
    let mp = ModalPoint {
        omega_rad_s: &[1e5],
        sigma_p: &[1.0],
        damping_ratio: 0.01,
    };
    assert!(impact::contact_step_cap(1000.0, 1e5) > CONTACT_STEP_BUDGET);
    let r = impact::spring_dashpot(&mp, &c, 2.0, false);
    assert_eq!(r.steps, CONTACT_STEP_BUDGET);
    assert!(!r.separated);
}

#[test]
fn item6_shipped_contacts_take_fewer_steps_than_the_budget_assumes() {
    // The sweep budget estimates a contact as two rigid-wall contact times; check it against
    // the step counter on every shipped spring-dashpot bat along the whole bat.
    let mut checked = 0;
    for (name, text) in swinglab::bat::SHIPPED {
        let p = BatProfile::from_toml(text, Path::new(name)).unwrap();
        let rig = Rig::new(&p).unwrap();
        if rig.contact_model != swinglab::bat::profile::ContactModel::SpringDashpot {
            continue;
        }
        let omegas: Vec<f64> = rig.modes.iter().map(|m| m.omega_rad_s).collect();
        let estimate = rig.contact_work() / rig.modes.len() as f64;
        for i in 0..=20 {
            let x = p.bat.length_m * (0.05 + 0.95 * i as f64 / 20.0);
            let sigma: Vec<f64> = rig.modes.iter().map(|m| m.shape.value(x)).collect();
            let mp = ModalPoint {
                omega_rad_s: &omegas,
                sigma_p: &sigma,
                damping_ratio: rig.damping_ratio,
            };
            let v = rig.bat_speed_mps(x, rig.equal_energy_joint_velocity(x));
            let r = impact::spring_dashpot(&mp, &rig.contact, v, false);
            assert!(r.separated, "{name} at {x}");
            assert!(
                (r.steps as f64) <= estimate,
                "{name} at {x}: {} steps, estimate {estimate}",
                r.steps
            );
        }
        checked += 1;
    }
    assert!(checked >= 3, "{checked}");
}

#[test]
fn item6_a_sweep_over_its_budget_is_refused_before_any_point() {
    let p = BatProfile::from_toml(bat("wood-rod"), Path::new("w.toml")).unwrap();
    let rig = Rig::new(&p).unwrap();
    let most = rig.max_sweep_points(FeatureSource::Sampled);
    assert!((1000..100_000).contains(&most), "{most}");
    assert!(rig.sweep_work(most, FeatureSource::Sampled) <= swinglab::bat::rig::SWEEP_WORK_BUDGET);
    match rig.sweep(most + 1, FeatureSource::Sampled, 1) {
        Err(RigError::Budget(m)) => {
            assert!(m.contains(&format!("at most {most} points")), "{m}")
        }
        other => panic!("{:?}", other.map(|s| s.p_m.len())),
    }
    // The CLI says the same, naming the option.
    let (code, _, err) = run(
        &[
            "bat", "sweep", "wood-rod", "--points", "100000", "--source", "sampled",
        ],
        None,
    );
    assert_eq!(code, Some(1));
    assert!(
        err.contains("--points 100000: a sweep of 100000 points"),
        "{err}"
    );
}

#[test]
fn item6_fe_meshes_are_on_a_budget() {
    let p = BatProfile::from_toml(bat("baseball-bat"), Path::new("b.toml")).unwrap();
    let r = swinglab::bat::fe::modes(&p.bat, swinglab::bat::fe::FeSupport::FreeFree, 100_000, 3);
    assert!(
        matches!(
            r,
            Err(swinglab::bat::fe::FeError::Budget { elements: 100_000 })
        ),
        "{:?}",
        r.err()
    );
    let t = with(bat("baseball-bat"), "elements", "elements = 5000");
    let e = bat_err(&t);
    assert_eq!(e.key.as_deref(), Some("features.elements"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Item 7: physically meaningful ranges
// ---------------------------------------------------------------------------------------------

#[test]
fn item7_meaningless_profile_values_are_refused_in_the_documented_form() {
    let cases = [
        (
            "wood-rod",
            "density_kg_m3",
            "density_kg_m3 = 1e-308",
            "bat.density_kg_m3",
        ),
        (
            "wood-1m",
            "diameter_m",
            "diameter_m = 1e-308",
            "bat.section.diameter_m",
        ),
        (
            "wood-rod",
            "length_m = 0.30",
            "length_m = 1e-308",
            "range.length_m",
        ),
        (
            "wood-rod",
            "contact_time_s",
            "contact_time_s = 10",
            "ball.contact_time_s",
        ),
        (
            "wood-rod",
            "torque_noise_nm",
            "torque_noise_nm = 1e300",
            "sensor.torque_noise_nm",
        ),
    ];
    for (name, starts, new, key) in cases {
        let t = with(bat(name), starts, new);
        let e = bat_err(&t);
        let line = line_of(&t, new);
        let value = new.split(" = ").nth(1).unwrap();
        let leaf = key.rsplit('.').next().unwrap();
        let s = e.to_string();
        let head = format!("x.toml:{line}: key {key} = {value}: expected ");
        assert!(s.starts_with(&head), "{s}");
        // `A ≤ KEY ≤ B UNIT (why)`.
        let rest = &s[head.len()..];
        assert!(rest.contains(&format!(" ≤ {leaf} ≤ ")), "{s}");
        assert!(rest.ends_with(')') && rest.contains(" ("), "{s}");
    }
    let e = bat_err(&with(
        bat("wood-rod"),
        "length_m = 0.30",
        "length_m = 1e-308",
    ));
    assert_eq!(
        e.to_string(),
        format!(
            "x.toml:{}: key range.length_m = 1e-308: expected 0.02 ≤ length_m ≤ 3 m (at least the \
             paper's 2 cm test grid (Sec. IV-C); the robot's range is 0.3 m (Sec. IV-A))",
            line_of(bat("wood-rod"), "length_m = 0.30")
        )
    );
}

#[test]
fn item7_set_refuses_meaningless_values() {
    for (line, col) in [
        ("set rate 1", 10),
        ("set noise 1e300", 11),
        ("set angle_noise -1", 17),
        ("set tol 5", 9),
        ("set max 1", 9),
        ("set alpha 1e9", 11),
        ("set qmax 1e308", 10),
        ("set qmax 0.5", 10),
        ("set pmax 0", 10),
        ("set cutoff 1e9", 12),
        ("auto max=2", 10),
        ("auto tol=-1", 10),
    ] {
        let e = Command::parse(line).unwrap_err();
        assert_eq!(e.column, col, "{line}: {}", e.expected);
        assert!(e.expected.contains(" ≤ "), "{line}: {}", e.expected);
    }
    // Every `set` range is the range of the profile key it overrides.
    use swinglab::bat::profile::ranges as b;
    assert_eq!(Param::Rate.range(), &b::RATE_HZ);
    assert_eq!(Param::Noise.range(), &b::TORQUE_NOISE_NM);
    assert_eq!(
        Param::Qmax.range(),
        &swinglab::pitch::profile::ranges::QM_DOT_MAX_RAD_S
    );
}

#[test]
fn item7_the_sensor_must_resolve_the_modes_of_the_cutoff() {
    // wood-rod: f2 = 81.8 Hz is the first mode above the default cut-off (27.7 Hz): a 100 Hz
    // sensor (in range) cannot sample it (Nyquist 50 Hz), so τ_ratio would have no high band.
    let t = with(bat("wood-rod"), "rate_hz", "rate_hz = 100.0");
    let e = rig_err(&t);
    assert_eq!(e.key.as_deref(), Some("sensor.rate_hz"), "{e}");
    assert_eq!(e.line, Some(line_of(&t, "rate_hz")), "{e}");
    assert!(e.expected.contains("above 163.7 Hz: f2 = 81.8 Hz"), "{e}");
    // The same at the console, and a cut-off below f1 or above the highest mode.
    let mut e = engine();
    e.handle(&Command::Profile("bats/wood-rod".into())).unwrap();
    for (p, v, what) in [
        (Param::Rate, 150.0, "above 163.7 Hz"),
        (Param::Cutoff, 1.0, "f1 = 9.4 Hz < cut-off"),
        (Param::Cutoff, 30_000.0, "< f10 = 4136.6 Hz"),
    ] {
        let r = e.handle(&Command::Set(p, v)).unwrap_err();
        assert!(r.0.contains(what), "{r}");
    }
    e.handle(&Command::Set(Param::Rate, 200.0)).unwrap();
    e.handle(&Command::Swing(1)).unwrap();
    e.wait().unwrap();
    let tau = e.quantity("tau_ratio").unwrap();
    assert!(tau.is_finite() && tau < 1e6, "{tau}");
}

// ---------------------------------------------------------------------------------------------
// Item 8: every profile error names file, line, key and value
// ---------------------------------------------------------------------------------------------

/// (line, dotted key, key) of every `key = value` line of a plain-table profile.
fn keys_of(text: &str) -> Vec<(usize, String, String)> {
    let mut table = String::new();
    let mut counts = std::collections::HashMap::<String, usize>::new();
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.split('#').next().unwrap().trim();
        if let Some(h) = l.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
            let n = counts.entry(h.to_string()).or_insert(0);
            table = format!("{h}[{n}]");
            *n += 1;
        } else if let Some(h) = l.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            table = h.to_string();
        } else if let Some((k, _)) = l.split_once('=') {
            let k = k.trim().to_string();
            let path = if table.is_empty() {
                k.clone()
            } else {
                format!("{table}.{k}")
            };
            out.push((i + 1, path, k));
        }
    }
    out
}

fn replace_line(text: &str, line: usize, new: &[String]) -> String {
    let mut out: Vec<String> = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if i + 1 == line {
            out.extend(new.iter().cloned());
        } else {
            out.push(l.to_string());
        }
    }
    out.join("\n") + "\n"
}

#[test]
fn item8_every_pitcher_and_bat_key_wrong_type_duplicate_unknown_missing() {
    let optional = [
        "bat.second_moment_m4",
        "arm.forearm_inertia_term",
        "limits.spring_range_constraint",
        "description",
    ];
    let mut profiles: Vec<(&str, &str)> = vec![("p.toml", PITCHER)];
    profiles.extend(swinglab::bat::SHIPPED.iter().map(|(_, t)| ("b.toml", *t)));
    let mut errors = 0;
    for (file, text) in profiles {
        let load = |t: &str| {
            if file == "p.toml" {
                PitcherProfile::from_toml(t, Path::new(file)).err()
            } else {
                BatProfile::from_toml(t, Path::new(file)).err()
            }
        };
        for (line, path, key) in keys_of(text) {
            let original = text.lines().nth(line - 1).unwrap().to_string();
            let is_string = original.contains('"');
            let wrong = if is_string { "12.5" } else { "\"abc\"" };
            let cases: Vec<(String, usize, String)> = vec![
                (
                    replace_line(text, line, &[format!("{key} = {wrong}")]),
                    line,
                    path.clone(),
                ),
                (
                    replace_line(text, line, &[original.clone(), original.clone()]),
                    line + 1,
                    path.clone(),
                ),
                (
                    replace_line(
                        text,
                        line,
                        &[original.replacen(&key, &format!("{key}_x"), 1)],
                    ),
                    line,
                    format!("{path}_x"),
                ),
            ];
            for (t, l, k) in cases {
                let e = load(&t).unwrap_or_else(|| panic!("{file}: {k} accepted"));
                let s = e.to_string();
                // Strings like `shape = 12.5` fail the type; the value is shown as written.
                assert_eq!(e.key.as_deref(), Some(k.as_str()), "{s}");
                assert_eq!(e.line, Some(l), "{s}");
                assert!(e.value.is_some(), "{s}");
                assert!(s.starts_with(&format!("{file}:{l}: key {k} = ")), "{s}");
                errors += 1;
            }
            // Missing: a required key names itself and its table's line.
            let t = replace_line(text, line, &[]);
            match load(&t) {
                Some(e) if e.expected.starts_with("missing") => {
                    assert_eq!(e.key.as_deref(), Some(path.as_str()), "{e}");
                    assert!(e.line.is_some(), "{e}");
                    errors += 1;
                }
                Some(e) => assert!(e.key.is_some() && e.line.is_some(), "{e}"),
                None => assert!(
                    optional.contains(&path.as_str())
                        || path.starts_with("features.")
                        || path.starts_with("swing.")
                        || path.starts_with("controller."),
                    "{file}: removing {path} was accepted"
                ),
            }
        }
    }
    assert!(errors > 600, "{errors}");
}

#[test]
fn item8_a_grid_of_one_step_fails_at_read_time_with_file_line_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("n1.toml");
    let t = PITCHER.replace("dt_s = 0.0025", "dt_s = 2.0");
    std::fs::write(&path, &t).unwrap();
    let e = PitcherProfile::load(&path).unwrap_err();
    assert_eq!(e.file, path);
    assert_eq!(e.key.as_deref(), Some("discretisation.dt_s"));
    assert_eq!(e.line, Some(line_of(&t, "dt_s")));
    assert_eq!(e.value.as_deref(), Some("2.0"));
}

// ---------------------------------------------------------------------------------------------
// Item 9: files that are not profiles, unbounded scripts, BOM, long values, broken pipes
// ---------------------------------------------------------------------------------------------

#[test]
fn item9_a_directory_fifo_or_device_says_what_it_is_and_which_path() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo.toml");
    assert!(
        Process::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let d = dir.path().to_str().unwrap().to_string();
    let f = fifo.to_str().unwrap().to_string();
    for (arg, what) in [
        (d.as_str(), "is a directory"),
        (f.as_str(), "is a FIFO (named pipe)"),
        ("/dev/null", "is a character device"),
    ] {
        let e = BatProfile::load(&swinglab::profile::resolve(arg, "bats")).unwrap_err();
        assert_eq!(e.file, Path::new(arg), "the path as given, not rewritten");
        assert!(e.to_string().contains(&format!("{arg} {what}")), "{e}");
        let e = load_profile(arg).err().unwrap();
        assert!(e.contains(&format!("{arg} {what}")), "{e}");
    }
    let (code, _, err) = run(&["bat", "modes", "/dev/null"], None);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("/dev/null: cannot read profile: /dev/null is a character device"),
        "{err}"
    );
    // A missing name lists every path tried.
    let e = swinglab::profile::find("no-such-bat", "bats").unwrap_err();
    assert!(e.to_string().contains("bats/no-such-bat.toml"), "{e}");
}

#[test]
fn item9_a_pitcher_file_anywhere_loads_as_a_pitcher() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("my-arm.toml");
    std::fs::write(&path, PITCHER.replace("dt_s = 0.0025", "dt_s = \"abc\"")).unwrap();
    let e = load_profile(path.to_str().unwrap()).err().unwrap();
    assert!(
        e.contains("key discretisation.dt_s = \"abc\": invalid type"),
        "{e}"
    );
    std::fs::write(&path, PITCHER).unwrap();
    assert!(matches!(
        load_profile(path.to_str().unwrap()),
        Ok(LoadedProfile::Pitcher(_))
    ));
}

/// `yes`: an endless stream of "y\n".
struct Yes(usize);
impl Read for Yes {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        for b in buf.iter_mut() {
            *b = if self.0.is_multiple_of(2) {
                b'y'
            } else {
                b'\n'
            };
            self.0 += 1;
        }
        Ok(buf.len())
    }
}

#[test]
fn item9_endless_scripts_stop_at_the_size_cap() {
    let Err(e) = script::read_script(Yes(0), "-") else {
        panic!("an endless script was read");
    };
    assert_eq!((e.line, e.column), (script::MAX_SCRIPT_BYTES / 2 + 1, 1));
    assert!(e.message.contains("goes on past 8388608 bytes"), "{e}");
    let zero = std::fs::File::open("/dev/zero").unwrap();
    let Err(e) = script::read_script(zero, "/dev/zero") else {
        panic!("/dev/zero was read");
    };
    assert_eq!((e.line, e.column), (1, script::MAX_SCRIPT_BYTES + 1));
    // Through the binary too (stdin from /dev/zero).
    let out = Process::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(["run", "--no-record", "-"])
        .stdin(std::fs::File::open("/dev/zero").unwrap())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("-:1:8388609: the script goes on past"),
        "{err}"
    );
}

#[test]
fn item9_long_lines_are_refused_and_parsing_is_linear() {
    // One line of a million words: refused at the 4097th character.
    let text = format!("swing {}\n", "x ".repeat(1_000_000));
    let e = script::parse("w.swl", &text).unwrap_err();
    assert_eq!((e.line, e.column), (1, 4097));
    assert!(e.message.starts_with("line of 2000006 characters"), "{e}");
    // 2000 valid lines of 680 words each (8 MB): parsed in one pass per line (a quadratic
    // split took ~5e9 character steps here).
    let line = format!("auto{}", " max=3".repeat(680));
    let text = vec![line; 2000].join("\n");
    let s = script::parse("w.swl", &text).unwrap();
    assert_eq!(s.lines.len(), 2000);
    // Columns are counted in characters.
    let e = script::parse("u.swl", "ünï swing").unwrap_err();
    assert_eq!(e.column, 1);
    let e = script::parse("u.swl", "swing ünï").unwrap_err();
    assert_eq!(e.column, 7);
}

#[test]
fn item9_a_bom_is_accepted() {
    let with_bom = script::parse("b.swl", "\u{feff}profile bats/wood-rod\nswing 2\n").unwrap();
    let without = script::parse("b.swl", "profile bats/wood-rod\nswing 2\n").unwrap();
    assert_eq!(with_bom, without);
}

#[test]
fn item9_long_values_are_abbreviated_in_errors() {
    let t = with(
        bat("wood-rod"),
        "rate_hz",
        &format!("rate_hz = [{}]", "1.0, ".repeat(100_000)),
    );
    let s = bat_err(&t).to_string();
    assert!(s.len() < 300, "{}", s.len());
    assert!(s.contains("… (500002 characters)"), "{s}");
    let e = Command::parse(&format!("set rate {}", "9".repeat(4000))).unwrap_err();
    assert!(e.expected.len() < 300, "{}", e.expected.len());
}

#[test]
fn item9_a_name_resolved_in_the_build_tree_says_which_file() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = run(&["bat", "modes", "wood-rod", "--json"], Some(dir.path()));
    assert_eq!(code, Some(0), "{err}");
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/profiles/bats/wood-rod.toml");
    assert!(
        err.contains(&format!(
            "note: profile `wood-rod` is {file} (from the build tree's"
        )),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["path"], file);
    // A session says it in its `profile` event.
    let script = dir.path().join("s.swl");
    std::fs::write(&script, "profile wood-rod\n").unwrap();
    let (code, out, err) = run(
        &["run", "--no-record", script.to_str().unwrap()],
        Some(dir.path()),
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains(&format!("profile wood-rod (bat, {file}), seed")),
        "{out}"
    );
    let (_, help, _) = run(&["--help"], None);
    assert!(
        help.contains(concat!(env!("CARGO_MANIFEST_DIR"), "/profiles")),
        "{help}"
    );
}

/// Run with stdout a pipe whose reader is gone before the first write: the read end is closed
/// before the child starts (closing it after `spawn` raced the child's first write, which then
/// went into the pipe's buffer and the run exited 0).
fn closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Process::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(args)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn item9_a_closed_stdout_ends_quietly_with_141() {
    for args in [
        &["bat", "modes", "wood-rod"][..],
        &["bat", "modes", "wood-rod", "--json"],
        &["bat", "sweep", "wood-rod", "--points", "21"],
        &["bat", "sweep", "copper-tube", "--points", "21", "--json"],
    ] {
        let (code, err) = closed_stdout(args);
        assert_eq!(code, Some(141), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: quiet, found {err}");
    }
}

/// `swinglab pitch table dlr-pitcher | head -3`: the header and the first row come as soon as
/// row 1 is solved, and when the reader has gone the table stops at once (a watcher sees the
/// pipe's reader gone), at the latest in the row after the first, instead of solving all seven
/// (its progress on stderr names the rows it started).
#[test]
fn item9_pitch_table_into_head_gets_row_one_and_stops() {
    use std::io::{BufRead, BufReader};
    let mut child = Process::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(["pitch", "table", "dlr-pitcher", "--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let head: Vec<String> = (0..3).map(|_| lines.next().unwrap().unwrap()).collect();
    drop(lines);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(head[0].starts_with("Table 2, Lᵖ constraints"), "{head:?}");
    let row1: Vec<&str> = head[2].split_whitespace().collect();
    assert_eq!(row1[0], "3.787", "{head:?}");
    let d: f64 = row1[1].parse().unwrap();
    assert!((13.41..14.0).contains(&d), "row 1 distance {d}");
    assert_eq!(row1.last(), Some(&"yes"), "{head:?}");
    assert_eq!(out.status.code(), Some(141), "{err}");
    let started = err.matches("Q_max = ").count();
    assert!((1..=2).contains(&started), "rows started: {started}\n{err}");
    assert!(!err.contains("Q_max = 5 rad/s"), "{err}");
    // row 2 was stopped, not solved to its end (217 iterations by continuation) before a
    // write found the pipe closed
    let row2 = err.split("Q_max = 4 rad/s").nth(1).unwrap_or("");
    let last_it = row2
        .split("iteration")
        .skip(1)
        .filter_map(|t| t.split_whitespace().next()?.parse::<usize>().ok())
        .max()
        .unwrap_or(0);
    assert!(last_it < 150, "row 2 ran to iteration {last_it}\n{err}");
}

/// `swinglab run SCRIPT 2>&1 | head -1`: stderr a pipe whose reader is gone. The messages are
/// dropped, the run neither panics (101) nor stops early: the session is recorded in full.
#[test]
fn item9_a_closed_stderr_neither_panics_nor_loses_the_session() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.swl");
    std::fs::write(&script, "profile bats/wood-rod\nseed 3\nswing 3\n").unwrap();
    let rec = dir.path().join("s.mcap");
    let mut child = Process::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(["run", script.to_str().unwrap(), "--record"])
        .arg(&rec)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status:?}");
    let r = swinglab::record::open(&rec).unwrap();
    assert_eq!(r.iter(Some("/hitter/hit")).count(), 3);
}
