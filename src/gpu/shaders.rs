//! The WGSL sources, embedded, and the one resolver that composes them: a line
//! `//!include NAME.wgsl` at the top of a file is replaced by that file's (resolved)
//! text, each file at most once. The runtime pipelines and tests/gpu_shaders.rs both go
//! through [`resolve`], so what naga validates in CI is what the device compiles.

/// Every file in `shaders/`, by name. tests/gpu_shaders.rs checks the folder holds no
/// other `.wgsl` file.
pub const FILES: &[(&str, &str)] = &[
    (
        "display_rgba8.wgsl",
        include_str!("../../shaders/display_rgba8.wgsl"),
    ),
    (
        "display_blit.wgsl",
        include_str!("../../shaders/display_blit.wgsl"),
    ),
    ("common.wgsl", include_str!("../../shaders/common.wgsl")),
    (
        "workgroup_scan.wgsl",
        include_str!("../../shaders/workgroup_scan.wgsl"),
    ),
    (
        "visible_faces.wgsl",
        include_str!("../../shaders/visible_faces.wgsl"),
    ),
    (
        "scan_blocks.wgsl",
        include_str!("../../shaders/scan_blocks.wgsl"),
    ),
    ("compact.wgsl", include_str!("../../shaders/compact.wgsl")),
    (
        "skip_common.wgsl",
        include_str!("../../shaders/skip_common.wgsl"),
    ),
    (
        "skip_active.wgsl",
        include_str!("../../shaders/skip_active.wgsl"),
    ),
    (
        "skip_count.wgsl",
        include_str!("../../shaders/skip_count.wgsl"),
    ),
    (
        "skip_compact.wgsl",
        include_str!("../../shaders/skip_compact.wgsl"),
    ),
    (
        "skip_dispatch.wgsl",
        include_str!("../../shaders/skip_dispatch.wgsl"),
    ),
    (
        "march_common.wgsl",
        include_str!("../../shaders/march_common.wgsl"),
    ),
    ("tf_exact.wgsl", include_str!("../../shaders/tf_exact.wgsl")),
    (
        "march_sampled.wgsl",
        include_str!("../../shaders/march_sampled.wgsl"),
    ),
    ("march.wgsl", include_str!("../../shaders/march.wgsl")),
    (
        "refine_common.wgsl",
        include_str!("../../shaders/refine_common.wgsl"),
    ),
    (
        "refine_cells.wgsl",
        include_str!("../../shaders/refine_cells.wgsl"),
    ),
    (
        "refine_decide.wgsl",
        include_str!("../../shaders/refine_decide.wgsl"),
    ),
    (
        "refine_dispatch.wgsl",
        include_str!("../../shaders/refine_dispatch.wgsl"),
    ),
    (
        "preintegrate.wgsl",
        include_str!("../../shaders/preintegrate.wgsl"),
    ),
    (
        "segments_common.wgsl",
        include_str!("../../shaders/segments_common.wgsl"),
    ),
    (
        "segments_gather.wgsl",
        include_str!("../../shaders/segments_gather.wgsl"),
    ),
    (
        "segments_fill.wgsl",
        include_str!("../../shaders/segments_fill.wgsl"),
    ),
    (
        "segments_composite.wgsl",
        include_str!("../../shaders/segments_composite.wgsl"),
    ),
    (
        "raster_common.wgsl",
        include_str!("../../shaders/raster_common.wgsl"),
    ),
    (
        "raster_grid.wgsl",
        include_str!("../../shaders/raster_grid.wgsl"),
    ),
    (
        "raster_dispatch.wgsl",
        include_str!("../../shaders/raster_dispatch.wgsl"),
    ),
    (
        "raster_count.wgsl",
        include_str!("../../shaders/raster_count.wgsl"),
    ),
    (
        "entry_blocks.wgsl",
        include_str!("../../shaders/entry_blocks.wgsl"),
    ),
    (
        "entry_offsets.wgsl",
        include_str!("../../shaders/entry_offsets.wgsl"),
    ),
    (
        "raster_fill.wgsl",
        include_str!("../../shaders/raster_fill.wgsl"),
    ),
    (
        "entries_sort.wgsl",
        include_str!("../../shaders/entries_sort.wgsl"),
    ),
    (
        "raster_hw_count.wgsl",
        include_str!("../../shaders/raster_hw_count.wgsl"),
    ),
];

/// The compute files with an entry point (`main`, one per file); the render files are
/// [`RENDER_ENTRY_POINTS`], the rest are shared includes.
pub const ENTRY_POINTS: &[&str] = &[
    "visible_faces.wgsl",
    "scan_blocks.wgsl",
    "compact.wgsl",
    "skip_active.wgsl",
    "skip_count.wgsl",
    "skip_compact.wgsl",
    "skip_dispatch.wgsl",
    "march.wgsl",
    "refine_cells.wgsl",
    "refine_decide.wgsl",
    "refine_dispatch.wgsl",
    "preintegrate.wgsl",
    "raster_grid.wgsl",
    "raster_dispatch.wgsl",
    "raster_count.wgsl",
    "entry_blocks.wgsl",
    "entry_offsets.wgsl",
    "raster_fill.wgsl",
    "entries_sort.wgsl",
    "segments_gather.wgsl",
    "segments_fill.wgsl",
    "segments_composite.wgsl",
    "display_rgba8.wgsl",
];

/// Shared includes that read their includer's bindings (`params` and `tf`, or `refine`
/// and `offsets`): they validate only inside the entry points that include them, not on
/// their own.
pub const BINDING_INCLUDES: &[&str] =
    &["tf_exact.wgsl", "march_sampled.wgsl", "refine_common.wgsl"];

/// The entry point every tetcast compute shader uses.
pub const ENTRY_POINT: &str = "main";

/// The render files: a vertex entry point [`VERTEX_ENTRY_POINT`] and a fragment entry
/// point [`FRAGMENT_ENTRY_POINT`] each: the measured alternative of src/gpu/raster_hw.rs
/// (not used by the renderer) and the display blit a UI draws frames with
/// (src/gpu/display.rs `DisplayBlit`).
pub const RENDER_ENTRY_POINTS: &[&str] = &["raster_hw_count.wgsl", "display_blit.wgsl"];

/// The vertex entry point of the files in [`RENDER_ENTRY_POINTS`].
pub const VERTEX_ENTRY_POINT: &str = "vs_main";

/// The fragment entry point of the files in [`RENDER_ENTRY_POINTS`].
pub const FRAGMENT_ENTRY_POINT: &str = "fs_main";

const INCLUDE: &str = "//!include ";

/// Why a shader could not be composed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShaderError {
    #[error("no shader file named \"{0}\" (known: {known})", known = known_names())]
    UnknownFile(String),
}

fn known_names() -> String {
    FILES.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

/// The embedded text of one file, unresolved.
pub fn source(name: &str) -> Result<&'static str, ShaderError> {
    FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
        .ok_or_else(|| ShaderError::UnknownFile(name.to_string()))
}

/// The file `name` with its includes replaced.
pub fn resolve(name: &str) -> Result<String, ShaderError> {
    resolve_source(source(name)?)
}

/// `text` with its `//!include` lines replaced by the named files (each once, nested
/// includes resolved depth first); for shaders not in `shaders/`, such as test kernels.
pub fn resolve_source(text: &str) -> Result<String, ShaderError> {
    let mut included = Vec::new();
    let mut out = String::with_capacity(text.len() * 2);
    append(text, &mut included, &mut out)?;
    Ok(out)
}

fn append(
    text: &str,
    included: &mut Vec<&'static str>,
    out: &mut String,
) -> Result<(), ShaderError> {
    for line in text.lines() {
        match line.trim().strip_prefix(INCLUDE) {
            Some(name) => {
                let name = name.trim();
                let (known, body) = FILES
                    .iter()
                    .find(|(n, _)| *n == name)
                    .ok_or_else(|| ShaderError::UnknownFile(name.to_string()))?;
                if !included.contains(known) {
                    included.push(known);
                    out.push_str(&format!("// ---- begin {known} ----\n"));
                    append(body, included, out)?;
                    out.push_str(&format!("// ---- end {known} ----\n"));
                }
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn includes_are_replaced_once() {
        let text = resolve_source("//!include common.wgsl\n//!include common.wgsl\nfn f() {}\n")
            .expect("known include");
        assert_eq!(text.matches("struct Camera").count(), 1);
        assert!(!text.contains(INCLUDE));
        assert!(text.ends_with("fn f() {}\n"));
    }

    #[test]
    fn unknown_include_is_an_error() {
        let err = resolve_source("//!include nope.wgsl\n").unwrap_err();
        assert!(err.to_string().contains("nope.wgsl"));
    }
}
