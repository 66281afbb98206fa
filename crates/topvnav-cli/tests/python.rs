//! The Python package, built and tested as a user would: `pip install ./python` into a
//! virtual environment (target/python-venv), then `pytest python/tests` against this
//! build's `topvnav` binary (the tests compare the two, episode by episode).
//!
//! Needs python3 and the PyPI registry (maturin, numpy, pytest, and habitat-lab, whose own
//! loader, `habitat.Env`, measures and `Benchmark` run over topvnav's simulator in
//! python/tests/test_habitat_lab.py). Where either is missing
//! the test says so and passes, unless TOPVNAV_REQUIRE_PYTHON=1 (as `.ci/run` sets it
//! whenever python3 exists), which turns any missing piece into a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The habitat-lab release the backend is tested against (PyPI; it installs without
/// habitat-sim, which has no wheel).
const HABITAT_LAB: &str = "habitat-lab==0.3.320260507";

fn required() -> bool {
    std::env::var("TOPVNAV_REQUIRE_PYTHON").is_ok_and(|v| v == "1")
}

/// Skips (or, when required, fails) with `why`.
fn unavailable(why: &str) {
    assert!(!required(), "TOPVNAV_REQUIRE_PYTHON=1 but {why}");
    eprintln!("skipped the Python package's tests: {why}");
}

fn run(cmd: &mut Command, what: &str) -> Result<String, String> {
    let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if out.status.success() {
        Ok(text)
    } else {
        Err(format!("{what} failed:\n{text}"))
    }
}

#[test]
fn the_python_package_builds_and_its_tests_pass() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let python = std::env::var("TOPVNAV_PYTHON").unwrap_or_else(|_| "python3".into());
    if Command::new(&python).arg("--version").output().map(|o| !o.status.success()).unwrap_or(true) {
        return unavailable(&format!("{python} is not available"));
    }
    let venv = target.join("python-venv");
    let bin = venv.join("bin");
    let py = bin.join("python");
    if !py.exists() {
        if let Err(e) = run(Command::new(&python).args(["-m", "venv"]).arg(&venv), "python3 -m venv") {
            return unavailable(&e);
        }
    }
    let has_habitat_lab =
        Command::new(&py).args(["-m", "pip", "show", "-q", "habitat-lab"]).output().is_ok_and(|o| o.status.success());
    if !(bin.join("maturin").exists() && bin.join("pytest").exists() && has_habitat_lab) {
        let pip = run(
            Command::new(&py).args(["-m", "pip", "install", "-q", "maturin>=1.5,<2", "numpy", "pytest", HABITAT_LAB]),
            &format!("pip install maturin numpy pytest {HABITAT_LAB}"),
        );
        if let Err(e) = pip {
            return unavailable(&e);
        }
    }
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    // The package's own target folder: this cargo holds the workspace's.
    let build = Command::new(&py)
        .args(["-m", "pip", "install", "-q", "--no-build-isolation", "--no-deps", "--force-reinstall"])
        .arg(root.join("python"))
        .env("PATH", &path)
        .env("CARGO_TARGET_DIR", target.join("python-build"))
        .current_dir(&root)
        .output()
        .expect("pip runs");
    assert!(
        build.status.success(),
        "pip install ./python failed:\n{}{}",
        String::from_utf8_lossy(&build.stdout),
        String::from_utf8_lossy(&build.stderr)
    );
    let tests = Command::new(&py)
        .args(["-m", "pytest", "-q", "python/tests"])
        .env("PATH", &path)
        .env("TOPVNAV_BIN", env!("CARGO_BIN_EXE_topvnav"))
        .current_dir(&root)
        .output()
        .expect("pytest runs");
    let text = format!("{}{}", String::from_utf8_lossy(&tests.stdout), String::from_utf8_lossy(&tests.stderr));
    eprintln!("{text}");
    assert!(tests.status.success(), "pytest failed:\n{text}");
    assert!(text.contains(" passed") && !text.contains("skipped"), "pytest ran every test:\n{text}");
}
