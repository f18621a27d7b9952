//! `tetcast view MESH [...]`: runs the `tetcast-viewer` binary found next to this one,
//! passing the arguments on, so that eframe stays out of the headless CLI.

use anyhow::{bail, Context, Result};
use std::ffi::OsString;
use std::path::Path;

/// The viewer's binary name.
const VIEWER: &str = "tetcast-viewer";

pub fn run(args: &[OsString]) -> Result<()> {
    let exe = std::env::current_exe().context("locating the tetcast binary")?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let viewer = dir.join(VIEWER);
    if !viewer.is_file() {
        bail!(
            "{} not found next to {}; build it with `{}` (scripts/demo.sh does)",
            VIEWER,
            exe.display(),
            build_command(dir)
        );
    }
    let status = std::process::Command::new(&viewer)
        .args(args)
        .status()
        .with_context(|| format!("starting {}", viewer.display()))?;
    if !status.success() {
        std::process::exit(status.code().unwrap_or(1));
    }
    Ok(())
}

/// The cargo command that puts the viewer in `dir`: target/<profile> names its profile;
/// anywhere else, a release build (then copy it next to `tetcast`).
fn build_command(dir: &Path) -> String {
    let profile = dir.file_name().and_then(|n| n.to_str());
    let in_target = dir
        .parent()
        .and_then(|p| p.file_name())
        .is_some_and(|n| n == "target");
    match (profile, in_target) {
        (Some("debug"), true) => format!("cargo build -p {VIEWER}"),
        (Some(other), true) if other != "release" => {
            format!("cargo build --profile {other} -p {VIEWER}")
        }
        _ => format!("cargo build --release -p {VIEWER}"),
    }
}
