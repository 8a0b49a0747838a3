//! The files `export` and `recover` write, and options refused before any work (found by
//! using the commands as a lab's scripts do): never over the input (also through a hard link),
//! never over an existing file without `--overwrite`, nothing written when the command has no
//! result; a budget too large for the clock, a console option before a subcommand, a profile
//! of the other kind, a negative number (`--points -1`) refused by the option's own check;
//! progress into a log without carriage returns; a `SWINGLAB_PROFILES` that is empty, missing
//! or a file.

use std::path::Path;
use std::process::Command as Process;

fn swinglab(args: &[&str], dir: &Path) -> (Option<i32>, String, String) {
    let out = Process::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(args)
        .current_dir(dir)
        .env(
            "SWINGLAB_PROFILES",
            concat!(env!("CARGO_MANIFEST_DIR"), "/profiles"),
        )
        .output()
        .expect("run swinglab");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A short recorded session (two hits) in `dir`: `s.mcap`.
fn recording(dir: &Path) -> Vec<u8> {
    std::fs::write(dir.join("s.swl"), "profile bats/wood-rod\nswing 2\n").unwrap();
    let (code, _, err) = swinglab(&["run", "s.swl", "--record", "s.mcap"], dir);
    assert_eq!(code, Some(0), "{err}");
    std::fs::read(dir.join("s.mcap")).unwrap()
}

/// No temporary file of ours is left in `dir`.
fn no_leftovers(dir: &Path) {
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".swinglab-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn export_never_writes_over_its_input_or_an_existing_file() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let bytes = recording(d);
    // the input itself
    let (code, _, err) = swinglab(
        &["export", "s.mcap", "--topic", "/command", "--csv", "s.mcap"],
        d,
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("refusing to write over the input file"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(d.join("s.mcap")).unwrap(),
        bytes,
        "the input is intact"
    );
    // an existing file: refused without --overwrite, replaced with it
    std::fs::write(d.join("old.csv"), "old data\n").unwrap();
    let (code, _, err) = swinglab(
        &[
            "export", "s.mcap", "--topic", "/command", "--csv", "old.csv",
        ],
        d,
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("old.csv: already exists; give --overwrite"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("old.csv")).unwrap(),
        "old data\n"
    );
    // a failed export (a typo in the topic) leaves the existing file as it was
    let (code, _, err) = swinglab(
        &[
            "export",
            "s.mcap",
            "--topic",
            "/hitter/hits",
            "--csv",
            "old.csv",
            "--overwrite",
        ],
        d,
    );
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(
        std::fs::read_to_string(d.join("old.csv")).unwrap(),
        "old data\n"
    );
    let (code, _, err) = swinglab(
        &[
            "export",
            "s.mcap",
            "--topic",
            "/command",
            "--csv",
            "old.csv",
            "--overwrite",
        ],
        d,
    );
    assert_eq!(code, Some(0), "{err}");
    let csv = std::fs::read_to_string(d.join("old.csv")).unwrap();
    assert!(csv.starts_with("log_time_ns,line,source\n"), "{csv}");
    assert!(csv.contains("swing 2"), "{csv}");
    no_leftovers(d);
}

#[test]
fn recover_never_writes_over_its_input_an_existing_file_or_a_file_of_nothing() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let bytes = recording(d);
    // a hard link to the input is the input
    std::fs::hard_link(d.join("s.mcap"), d.join("link.mcap")).unwrap();
    let (code, _, err) = swinglab(&["recover", "s.mcap", "link.mcap"], d);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("refusing to write over the input file"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(d.join("s.mcap")).unwrap(),
        bytes,
        "the input is intact"
    );
    // the library refuses it too
    let e = swinglab::record::recover(&d.join("s.mcap"), &d.join("link.mcap")).unwrap_err();
    assert!(
        e.to_string().contains("refusing to overwrite the input"),
        "{e}"
    );
    // an existing file
    std::fs::write(d.join("keep.mcap"), "precious").unwrap();
    let (code, _, err) = swinglab(&["recover", "s.mcap", "keep.mcap"], d);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(
        std::fs::read_to_string(d.join("keep.mcap")).unwrap(),
        "precious"
    );
    let (code, out, err) = swinglab(&["recover", "s.mcap", "keep.mcap", "--overwrite"], d);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        swinglab::record::open(&d.join("keep.mcap"))
            .unwrap()
            .intact()
    );
    // nothing readable: exit 1 and no OUT (an existing one stays as it was)
    std::fs::write(d.join("cut.mcap"), &bytes[..100]).unwrap();
    let (code, out, _) = swinglab(&["recover", "cut.mcap", "none.mcap"], d);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("none.mcap not written"), "{out}");
    assert!(!d.join("none.mcap").exists());
    let (code, _, _) = swinglab(&["recover", "cut.mcap", "keep.mcap", "--overwrite"], d);
    assert_eq!(code, Some(1));
    assert!(
        swinglab::record::open(&d.join("keep.mcap"))
            .unwrap()
            .intact()
    );
    // a missing input is said once
    let (code, _, err) = swinglab(
        &["export", "nope.mcap", "--topic", "/x", "--csv", "x.csv"],
        d,
    );
    assert_eq!(code, Some(1));
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    no_leftovers(d);
}

#[test]
fn options_a_command_cannot_use_are_refused_before_any_work() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // a budget beyond the clock's range: an error, not a panic
    for args in [
        &["pitch", "solve", "dlr-pitcher", "--max-seconds", "1e20"][..],
        &["pitch", "table", "dlr-pitcher", "--max-seconds", "1e20"],
    ] {
        let (code, _, err) = swinglab(args, d);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(
            err.contains("expected a wall-clock budget 0 < s ≤ 86400 s"),
            "{err}"
        );
    }
    // a console option before a subcommand would be ignored: refused
    std::fs::write(d.join("s.swl"), "profile bats/wood-rod\nswing 1\n").unwrap();
    let (code, _, err) = swinglab(&["--no-record", "run", "s.swl"], d);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--no-record is an option of the console"),
        "{err}"
    );
    assert!(
        !d.join("logs").exists(),
        "nothing ran, nothing was recorded"
    );
    // a profile of the other kind is named for what it is
    let (code, _, err) = swinglab(&["bat", "modes", "pitchers/dlr-pitcher"], d);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("expected a bat profile") && err.contains("this is a pitcher profile"),
        "{err}"
    );
    let (code, _, err) = swinglab(&["pitch", "solve", "bats/wood-rod"], d);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("expected a pitcher profile") && err.contains("this is a bat profile"),
        "{err}"
    );
}

#[test]
fn the_summary_of_a_damaged_file_says_damaged_and_its_seed_is_a_string() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(
        d.join("s.swl"),
        "profile bats/wood-rod\nseed 18446744073709551615\nswing 2\nexpect seed == 18446744073709551614\n",
    )
    .unwrap();
    let (code, _, err) = swinglab(&["run", "s.swl", "--record", "s.mcap"], d);
    assert_eq!(code, Some(2), "the wrong seed fails: {err}");
    assert!(
        err.contains("FAILED (actual 18446744073709551615)"),
        "{err}"
    );
    let (code, out, _) = swinglab(&["review", "s.mcap", "--summary", "--json"], d);
    assert_eq!(code, Some(0), "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["seed"], "18446744073709551615");
    assert_eq!(v["status"], "finished");
    // one byte of the first chunk flipped: finished, but damaged
    let mut b = std::fs::read(d.join("s.mcap")).unwrap();
    let rec = swinglab::record::open(&d.join("s.mcap")).unwrap();
    let chunk = &rec.chunks[0];
    b[(chunk.offset + chunk.length / 2) as usize] ^= 0x40;
    std::fs::write(d.join("flip.mcap"), &b).unwrap();
    let (code, out, _) = swinglab(&["review", "flip.mcap", "--summary", "--json"], d);
    assert_eq!(code, Some(3), "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "damaged", "{v}");
    let (_, out, _) = swinglab(&["review", "flip.mcap", "--summary"], d);
    assert!(
        out.lines().next().unwrap().ends_with("flip.mcap: damaged"),
        "{out}"
    );
}

#[test]
fn a_negative_number_reaches_the_options_own_check() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // (arguments, exit status, what the option's own check says)
    let cases: [(&[&str], i32, &str); 12] = [
        (
            &["bat", "sweep", "wood-rod", "--points", "-1"],
            1,
            "--points -1: expected 3 ≤ points ≤ 100000",
        ),
        (
            &["bat", "sweep", "wood-rod", "--points=-1"],
            1,
            "--points -1: expected 3 ≤ points ≤ 100000",
        ),
        (
            &["bat", "sweep", "wood-rod", "--cutoff-hz", "-3"],
            1,
            "--cutoff-hz -3: expected 0.1 ≤ cutoff-hz ≤ 50000 Hz",
        ),
        (
            &["bat", "modes", "wood-rod", "--count", "-1"],
            1,
            "--count -1: expected 1 ≤ count ≤ 60",
        ),
        (
            &["bat", "sweep", "wood-rod", "--seed", "-1"],
            2,
            "invalid value '-1' for '--seed <SEED>': expected a whole number from 0 to \
             18446744073709551615",
        ),
        (
            &["pitch", "solve", "dlr-pitcher", "--qmax", "-3"],
            1,
            "--qmax -3: expected 1 ≤ qmax ≤ 20 rad/s",
        ),
        (
            &["pitch", "solve", "dlr-pitcher", "--pmax", "-3"],
            1,
            "--pmax -3: expected 1 ≤ pmax ≤ 10000 W",
        ),
        (
            &["pitch", "solve", "dlr-pitcher", "--max-seconds", "-1"],
            1,
            "--max-seconds -1: expected a wall-clock budget",
        ),
        (
            &["pitch", "solve", "dlr-pitcher", "--threads", "-1"],
            1,
            "--threads -1: expected at least 1 thread",
        ),
        (
            &["pitch", "table", "dlr-pitcher", "--threads", "-2"],
            1,
            "--threads -2: expected at least 1 thread",
        ),
        (
            &["rig", "serve", "wood-rod", "--speed", "-2"],
            1,
            "--speed -2: expected a number > 0",
        ),
        (
            &["run", "-", "--live", "--live-wait", "-1"],
            2,
            "invalid value '-1' for '--live-wait <N>': expected a whole number from 0",
        ),
    ];
    for (args, code, expected) in cases {
        let (got, out, err) = swinglab(args, d);
        assert_eq!(got, Some(code), "{args:?}: {out}{err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
}

/// `pitch solve … 2>err.txt`: stderr a file or a pipe, not a terminal. A log gets whole lines
/// (the last iteration of each solve or row), no carriage returns; the results are unchanged.
#[test]
fn progress_into_a_log_has_no_carriage_returns() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let (code, out, err) = swinglab(&["pitch", "solve", "dlr-pitcher"], d);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains('\r'), "{err:?}");
    assert!(
        !err.is_empty() && err.lines().all(|l| l.starts_with("  iteration ")),
        "{err}"
    );
    assert!(
        out.contains("  distance    ") && out.contains("converged: true"),
        "{out}"
    );
    let (code, out, err) = swinglab(&["pitch", "table", "dlr-pitcher", "--threads", "1"], d);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains('\r'), "{err:?}");
    // each row named, then its last iteration
    let rows: Vec<&str> = err.lines().filter(|l| l.starts_with("Q_max = ")).collect();
    assert_eq!(rows.len(), 7, "{err}");
    assert!(rows[0] == "Q_max = 3.787 rad/s", "{err}");
    for row in err.split("Q_max = ").skip(1) {
        assert!(
            row.lines()
                .nth(1)
                .is_some_and(|l| l.starts_with("  iteration ")),
            "{err}"
        );
    }
    assert!(
        out.starts_with("Table 2, Lᵖ constraints") && out.contains("total "),
        "{out}"
    );
}

/// swinglab in `dir` with `SWINGLAB_PROFILES=value`.
fn swinglab_profiles(args: &[&str], dir: &Path, value: &str) -> (Option<i32>, String) {
    let out = Process::new(env!("CARGO_BIN_EXE_swinglab"))
        .args(args)
        .current_dir(dir)
        .env("SWINGLAB_PROFILES", value)
        .output()
        .expect("run swinglab");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_swinglab_profiles_that_is_no_directory_is_named_for_what_is_wrong() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let missing = d.join("no-such-dir");
    let file = d.join("a-file");
    std::fs::write(&file, "").unwrap();
    for (value, problem) in [
        (missing.display().to_string(), "no such directory"),
        (file.display().to_string(), "not a directory"),
    ] {
        let said = format!("SWINGLAB_PROFILES={value}: {problem}");
        // a name looked up by the subcommands, and by a session (`run`)
        for args in [
            &["bat", "modes", "wood-rod"][..],
            &["pitch", "solve", "dlr-pitcher"],
        ] {
            let (code, err) = swinglab_profiles(args, d, &value);
            assert_eq!(code, Some(1), "{args:?}: {err}");
            assert!(err.contains(&said), "{args:?}: {err}");
        }
        std::fs::write(d.join("s.swl"), "profile bats/wood-rod\n").unwrap();
        let (code, err) = swinglab_profiles(&["run", "s.swl", "--no-record"], d, &value);
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains(&said), "{err}");
        // a path is a path, whatever the variable says
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/profiles/bats/wood-rod.toml");
        let (code, err) = swinglab_profiles(&["bat", "modes", path], d, &value);
        assert_eq!(code, Some(0), "{err}");
    }
    // empty: ignored (not the directory ""), and said so where the lookup is reported; `d`
    // has no ./profiles, so the name resolves in the build tree, with its note
    let (code, err) = swinglab_profiles(&["bat", "modes", "wood-rod"], d, "");
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("from the build tree's profiles")
            && err.contains("SWINGLAB_PROFILES is set but empty: ignored"),
        "{err}"
    );
    let (code, err) = swinglab_profiles(&["bat", "modes", "no-such-bat"], d, "");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("SWINGLAB_PROFILES is set but empty: ignored")
            && !err.contains("name under  ("),
        "{err}"
    );
}

/// The console refuses a profile asked for by name that does not load or whose bat the rig
/// cannot use, before it takes the terminal: the whole error on stderr, exit 1 (it opened on no
/// profile with the error cut to the message line, and exited 0).
#[test]
fn the_console_refuses_a_profile_that_does_not_load() {
    let dir = tempfile::tempdir().unwrap();
    let rod = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bats/wood-rod.toml"),
    )
    .unwrap();
    // a range check of the reader, and a check that needs the bat's modes
    let bad_e = rod.replace("youngs_modulus_pa = 13.0e9", "youngs_modulus_pa = -13.0e9");
    std::fs::write(dir.path().join("neg.toml"), bad_e).unwrap();
    let low_cut = rod.replace(
        "amplitude = \"energy\"",
        "amplitude = \"energy\"\ncutoff_hz = 5.0",
    );
    std::fs::write(dir.path().join("cut.toml"), low_cut).unwrap();
    for (file, key) in [
        ("./neg.toml", "key bat.youngs_modulus_pa = -13.0e9"),
        (
            "./cut.toml",
            "key features.cutoff_hz = 5.0: expected f1 = 9.4 Hz < cut-off",
        ),
        ("./none.toml", "profile `./none.toml` not found"),
    ] {
        let (code, _, err) = swinglab(&["--profile", file, "--no-record"], dir.path());
        assert_eq!(code, Some(1), "{file}: {err}");
        assert!(err.contains(key), "{file}: {err}");
        assert!(!err.contains("needs a terminal"), "{file}: {err}");
    }
    // nothing asked for, and no profile to open: refused too
    let (code, err) = swinglab_profiles(&["--no-record"], dir.path(), "/nonexistent");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("profile `bats/wood-rod` not found")
            && err.contains("SWINGLAB_PROFILES=/nonexistent: no such directory"),
        "{err}"
    );
}

/// A pitcher session's summary counts its throws and says how the last solve ended.
#[test]
fn the_summary_of_a_pitcher_session_has_its_throws_and_the_last_solve() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(
        d.join("p.swl"),
        "profile pitchers/dlr-pitcher\nstep 3\nthrow\nthrow\nstep 2\n",
    )
    .unwrap();
    let (code, _, err) = swinglab(&["run", "p.swl", "--record", "p.mcap"], d);
    assert_eq!(code, Some(0), "{err}");
    let (code, out, _) = swinglab(&["review", "p.mcap", "--summary", "--json"], d);
    assert_eq!(code, Some(0), "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["throws"], 2, "{v}");
    assert_eq!(v["solve_status"], "continue", "{v}");
    assert_eq!(v["solve_converged"], false, "{v}");
    let (_, out, _) = swinglab(&["review", "p.mcap", "--summary"], d);
    assert!(out.contains("\n  throws      2\n"), "{out}");
    assert!(out.contains("\n  last solve  continue\n"), "{out}");
}
