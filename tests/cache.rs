//! The partition cache (src/cache.rs) end to end: `tetcast render --partitions P` computes
//! and stores the partition the first time ("miss"), reads it the second ("hit") and
//! renders the same image; a damaged entry is a miss and is written again; `--no-cache`
//! neither reads nor writes; `--cache` and `--no-cache` together are refused.

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cache");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir.join(name)
}

/// (success, stderr) of a tetcast run.
fn tetcast(args: &[&str]) -> (bool, String) {
    let (ok, _, err) = support::tetcast(args);
    (ok, err)
}

/// Renders `mesh` in 3 parts with `extra` flags; returns the stats and the image bytes.
fn render(mesh: &Path, name: &str, extra: &[&str]) -> (Value, Vec<u8>) {
    let (out, stats) = (
        scratch(&format!("{name}.npy")),
        scratch(&format!("{name}.json")),
    );
    let mut args = vec![
        "render",
        mesh.to_str().unwrap(),
        "--partitions",
        "3",
        "--size",
        "24x24",
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (ok, err) = tetcast(&args);
    assert!(ok, "{name}: {err}");
    let json = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    (json, std::fs::read(&out).unwrap())
}

fn entries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default()
}

#[test]
fn partitions_are_cached_by_content_and_reused() {
    let mesh = scratch("kuhn.vtu");
    let (ok, err) = tetcast(&[
        "generate",
        "kuhn",
        "--cells",
        "5",
        "-o",
        mesh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let dir = scratch("cache-dir");
    let _ = std::fs::remove_dir_all(&dir);
    let cache = ["--cache", dir.to_str().unwrap()];
    let (first, image) = render(&mesh, "first", &cache);
    assert_eq!(first["partition_cache"], "miss", "{first}");
    let stored = entries(&dir);
    assert_eq!(stored.len(), 1, "{stored:?}");
    let (second, again) = render(&mesh, "second", &cache);
    assert_eq!(second["partition_cache"], "hit", "{second}");
    assert_eq!(again, image, "the cached partition renders the same image");
    let counts = |stats: &Value| -> Vec<(u64, u64)> {
        let parts = stats["parts"].as_array().expect("parts");
        parts
            .iter()
            .map(|p| {
                (
                    p["tets"].as_u64().unwrap(),
                    p["tet_steps"].as_u64().unwrap(),
                )
            })
            .collect()
    };
    assert_eq!(counts(&second), counts(&first));
    // A damaged entry is a miss, and is written again.
    std::fs::write(&stored[0], b"damaged").unwrap();
    let (third, image3) = render(&mesh, "third", &cache);
    assert_eq!(third["partition_cache"], "miss", "{third}");
    assert_eq!(image3, image);
    assert!(std::fs::read(&stored[0]).unwrap().len() > 100, "rewritten");
    // Another part count is another entry.
    let mut four = cache.to_vec();
    four.extend(["--partitioner", "rcb"]);
    let (rcb, _) = render(&mesh, "rcb", &four);
    assert_eq!(rcb["partition_cache"], "miss");
    assert_eq!(entries(&dir).len(), 2);
}

#[test]
fn no_cache_reads_and_writes_nothing() {
    let mesh = scratch("kuhn-nocache.vtu");
    let (ok, err) = tetcast(&[
        "generate",
        "kuhn",
        "--cells",
        "4",
        "-o",
        mesh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let home = scratch("home");
    let _ = std::fs::remove_dir_all(&home);
    std::fs::create_dir_all(&home).unwrap();
    let out = scratch("nocache.npy");
    let stats = scratch("nocache.json");
    let status = Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .args([
            "render",
            mesh.to_str().unwrap(),
            "--partitions",
            "2",
            "--size",
            "16x16",
        ])
        .args([
            "--no-cache",
            "-o",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ])
        .env("HOME", &home)
        .env_remove("XDG_CACHE_HOME")
        .output()
        .expect("tetcast runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(json["partition_cache"], "off");
    // The default folder stays absent (other programs, Mesa's shader cache among them,
    // may write under HOME/.cache).
    let default = home.join(".cache").join("tetcast");
    assert!(!default.exists(), "{} was written", default.display());
    let (ok, err) = tetcast(&[
        "render",
        mesh.to_str().unwrap(),
        "--cache",
        "x",
        "--no-cache",
    ]);
    assert!(!ok && err.contains("--no-cache"), "{err}");
}
