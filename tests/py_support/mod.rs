//! The Python interpreter of the tests' independent checks (Python's `mcap` reader, `jsonschema`,
//! a `websockets` Foxglove client): the packages of `tests/py/requirements.txt`.
//!
//! When the system's `python3` lacks them, they are installed once into a virtual environment
//! under `target/test-python/`, so that `cargo test --release` passes on a fresh machine with only
//! Python 3 on it (nothing is installed into the system's Python).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The modules the Python checks import.
const MODULES: &str = "mcap, jsonschema, websockets";

/// A `python3` command with every package of `tests/py/requirements.txt` importable.
pub fn python3() -> Command {
    Command::new(interpreter())
}

fn has_packages(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", &format!("import {MODULES}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn run(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e} (the tests need python3)"));
    assert!(
        out.status.success(),
        "{what} failed ({cmd:?}):\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn interpreter() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        let system = PathBuf::from("python3");
        if has_packages(&system) {
            return system;
        }
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let venv = root.join("target/test-python");
        let python = venv.join("bin/python3");
        if !has_packages(&python) {
            if !python.exists() {
                run(
                    Command::new("python3").arg("-m").arg("venv").arg(&venv),
                    "making the tests' Python environment",
                );
            }
            run(
                Command::new(&python)
                    .args([
                        "-m",
                        "pip",
                        "install",
                        "--quiet",
                        "--disable-pip-version-check",
                        "-r",
                    ])
                    .arg(root.join("tests/py/requirements.txt")),
                "installing the tests' Python packages (needs the package index)",
            );
            assert!(
                has_packages(&python),
                "{} still cannot import {MODULES}",
                python.display()
            );
        }
        python
    })
}
