//! Every WGSL shader, composed by the runtime's resolver, parses and validates with naga,
//! and every mirrored struct in src/gpu/layout.rs has the size and member offsets naga
//! computes for its WGSL twin — no GPU needed, so a broken shader fails CI anywhere.

use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::collections::BTreeSet;
use tetcast::gpu::device::STORAGE_BUFFERS_PER_STAGE;
use tetcast::gpu::layout::{mirrored_structs, WORKGROUP_SIZE};
use tetcast::gpu::shaders::{
    self, BINDING_INCLUDES, ENTRY_POINT, ENTRY_POINTS, FILES, FRAGMENT_ENTRY_POINT,
    RENDER_ENTRY_POINTS, VERTEX_ENTRY_POINT,
};

fn parse_and_validate(name: &str, text: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(text)
        .unwrap_or_else(|e| panic!("{name} does not parse:\n{}", e.emit_to_string(text)));
    Validator::new(ValidationFlags::all(), Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name} does not validate:\n{}", e.emit_to_string(text)));
    module
}

/// The shared definitions as one module (common.wgsl and every shared include but those
/// that read their includer's bindings, which every entry point's validation covers).
fn shared_module() -> naga::Module {
    let text: String = FILES
        .iter()
        .filter(|(n, _)| {
            !ENTRY_POINTS.contains(n)
                && !RENDER_ENTRY_POINTS.contains(n)
                && !BINDING_INCLUDES.contains(n)
        })
        .map(|(n, _)| format!("//!include {n}\n"))
        .collect();
    let resolved = shaders::resolve_source(&text).expect("known includes");
    parse_and_validate("shared definitions", &resolved)
}

#[test]
fn every_file_in_shaders_is_embedded() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let on_disk: BTreeSet<String> = std::fs::read_dir(&dir)
        .expect("shaders/ exists")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    let embedded: BTreeSet<String> = FILES.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(on_disk, embedded, "src/gpu/shaders.rs FILES vs shaders/");
    for name in ENTRY_POINTS.iter().chain(RENDER_ENTRY_POINTS) {
        assert!(embedded.contains(*name), "{name} is not embedded");
    }
    for (name, text) in FILES {
        assert!(text.starts_with("//! "), "{name} must open with a //! line");
    }
}

#[test]
fn every_entry_point_parses_and_validates() {
    for name in ENTRY_POINTS {
        let text = shaders::resolve(name).expect("resolves");
        assert!(!text.contains("//!include"), "{name}: include left over");
        let module = parse_and_validate(name, &text);
        assert_eq!(
            module.entry_points.len(),
            1,
            "{name}: one entry point per file"
        );
        let ep = &module.entry_points[0];
        assert_eq!(ep.name, ENTRY_POINT, "{name}");
        assert_eq!(ep.stage, naga::ShaderStage::Compute, "{name}");
        assert_eq!(ep.workgroup_size, [WORKGROUP_SIZE, 1, 1], "{name}");
    }
}

/// The render files (src/gpu/raster_hw.rs): a vertex and a fragment entry point each,
/// within the storage-buffer limit per stage (counted over the whole file, an upper bound).
#[test]
fn every_render_entry_point_parses_and_validates() {
    for name in RENDER_ENTRY_POINTS {
        let text = shaders::resolve(name).expect("resolves");
        assert!(!text.contains("//!include"), "{name}: include left over");
        let module = parse_and_validate(name, &text);
        let mut stages: Vec<(String, naga::ShaderStage)> = module
            .entry_points
            .iter()
            .map(|ep| (ep.name.clone(), ep.stage))
            .collect();
        stages.sort_by_key(|(n, _)| n.clone());
        let mut wanted = vec![
            (
                FRAGMENT_ENTRY_POINT.to_string(),
                naga::ShaderStage::Fragment,
            ),
            (VERTEX_ENTRY_POINT.to_string(), naga::ShaderStage::Vertex),
        ];
        wanted.sort_by_key(|(n, _)| n.clone());
        assert_eq!(stages, wanted, "{name}: entry points");
        let storage = module
            .global_variables
            .iter()
            .filter(|(_, g)| matches!(g.space, naga::AddressSpace::Storage { .. }))
            .count() as u32;
        assert!(
            storage <= STORAGE_BUFFERS_PER_STAGE,
            "{name} binds {storage} storage buffers, the device request allows {STORAGE_BUFFERS_PER_STAGE}"
        );
    }
}

#[test]
fn shared_files_validate_on_their_own() {
    shared_module();
}

#[test]
fn a_broken_shader_is_caught() {
    let text = shaders::resolve_source(
        "//!include common.wgsl\n@compute @workgroup_size(1) fn main() { let x: u32 = 1.5; }\n",
    )
    .expect("resolves");
    let module = naga::front::wgsl::parse_str(&text);
    let validated = module.map(|m| {
        Validator::new(ValidationFlags::all(), Capabilities::all())
            .validate(&m)
            .is_ok()
    });
    assert!(!matches!(validated, Ok(true)), "a type error passed naga");
}

#[test]
fn mirrored_structs_match_the_wgsl_layout() {
    let module = shared_module();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    let mirrors = mirrored_structs();
    let mut seen = BTreeSet::new();
    for (handle, ty) in module.types.iter() {
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            continue;
        };
        let name = ty.name.as_deref().expect("named struct");
        let mirror = mirrors
            .iter()
            .find(|m| m.wgsl_name == name)
            .unwrap_or_else(|| panic!("WGSL struct {name} has no mirror in layout.rs"));
        seen.insert(name.to_string());
        assert_eq!(*span as usize, mirror.size, "{name}: size");
        assert_eq!(layouter[handle].size as usize, mirror.size, "{name}: size");
        let wgsl: Vec<(String, usize)> = members
            .iter()
            .map(|m| (m.name.clone().expect("named member"), m.offset as usize))
            .collect();
        let rust: Vec<(String, usize)> = mirror
            .members
            .iter()
            .map(|(n, o)| (n.to_string(), *o))
            .collect();
        assert_eq!(wgsl, rust, "{name}: members and offsets");
        println!(
            "{name}: {} bytes, {} members match",
            mirror.size,
            rust.len()
        );
    }
    let mirrored: BTreeSet<String> = mirrors.iter().map(|m| m.wgsl_name.to_string()).collect();
    assert_eq!(seen, mirrored, "mirrors without a WGSL struct");
}

#[test]
fn shared_constants_match_rust() {
    let module = shared_module();
    let literal = |wanted: &str| -> naga::Literal {
        let (_, c) = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(wanted))
            .unwrap_or_else(|| panic!("no constant {wanted}"));
        match module.global_expressions[c.init] {
            naga::Expression::Literal(l) => l,
            ref other => panic!("{wanted} = {other:?}"),
        }
    };
    use naga::Literal::{F32, U32};
    use tetcast::gpu::layout::{
        MARCH_ADAPTIVE, MARCH_EXACT, MARCH_FIXED, MARCH_PREINTEGRATED, MODE_ORTHOGRAPHIC,
        MODE_PERSPECTIVE,
    };
    assert_eq!(literal("WORKGROUP_SIZE"), U32(WORKGROUP_SIZE));
    assert_eq!(literal("MODE_PERSPECTIVE"), U32(MODE_PERSPECTIVE));
    assert_eq!(literal("MODE_ORTHOGRAPHIC"), U32(MODE_ORTHOGRAPHIC));
    assert_eq!(literal("MARCH_EXACT"), U32(MARCH_EXACT));
    assert_eq!(literal("MARCH_FIXED"), U32(MARCH_FIXED));
    assert_eq!(literal("MARCH_ADAPTIVE"), U32(MARCH_ADAPTIVE));
    assert_eq!(literal("MARCH_PREINTEGRATED"), U32(MARCH_PREINTEGRATED));
    use tetcast::gpu::twin::integrate::ADAPTIVE_MAX_STEPS;
    assert_eq!(literal("MARCH_ADAPTIVE_MAX_STEPS"), F32(ADAPTIVE_MAX_STEPS));
    use tetcast::gpu::march::{COUNTERS, SCALAR_COUNTERS, STEP_BANDS};
    assert_eq!(
        literal("MARCH_SCALAR_COUNTERS"),
        U32(SCALAR_COUNTERS as u32)
    );
    assert_eq!(literal("MARCH_STEP_BANDS"), U32(STEP_BANDS as u32));
    assert_eq!(literal("MARCH_COUNTER_WORDS"), U32(COUNTERS as u32));
    // The march's integration constants are the twin's.
    use tetcast::gpu::twin::integrate::{DEPTH_CUTOFF, THIN_DEPTH};
    assert_eq!(literal("MARCH_THIN_DEPTH"), F32(THIN_DEPTH));
    assert_eq!(literal("MARCH_DEPTH_CUTOFF"), F32(DEPTH_CUTOFF));
}

#[test]
fn storage_buffers_stay_within_the_requested_limit() {
    for name in ENTRY_POINTS {
        let module = parse_and_validate(name, &shaders::resolve(name).expect("resolves"));
        let storage = module
            .global_variables
            .iter()
            .filter(|(_, g)| matches!(g.space, naga::AddressSpace::Storage { .. }))
            .count() as u32;
        assert!(
            storage <= STORAGE_BUFFERS_PER_STAGE,
            "{name} binds {storage} storage buffers, the device request allows {STORAGE_BUFFERS_PER_STAGE}"
        );
    }
}
