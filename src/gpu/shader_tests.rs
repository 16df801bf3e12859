//! Every WGSL file parses and validates with naga, on the CPU (no adapter needed). All failures are
//! reported at once.

use super::shaders::{Shader, ALL_SHADERS};
use wgpu::naga;

#[test]
fn every_shader_validates() {
    let mut failures = Vec::new();
    for shader in ALL_SHADERS {
        let module = match naga::front::wgsl::parse_str(shader.source) {
            Ok(m) => m,
            Err(e) => {
                failures.push(format!("{}: parse error:\n{}", shader.name, e.emit_to_string(shader.source)));
                continue;
            }
        };
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        );
        if let Err(e) = validator.validate(&module) {
            failures.push(format!("{}: validation error:\n{}", shader.name, e.emit_to_string(shader.source)));
        }
    }
    assert!(failures.is_empty(), "{} shader(s) failed:\n{}", failures.len(), failures.join("\n"));
}

/// Every file in `shaders/` is a registered shader whose source ends with the file (a shared
/// snippet may come first), or a shared snippet that some registered shader's source begins with
/// (e.g. `dcre_pixel.wgsl`, prepended to `dcre.wgsl` and `dcre_map.wgsl`), so none goes
/// unvalidated.
#[test]
fn every_shader_file_is_registered() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name().into_string().unwrap();
        if !name.ends_with(".wgsl") {
            continue;
        }
        let text = std::fs::read_to_string(entry.path()).unwrap();
        match ALL_SHADERS.iter().find(|s| s.name == name) {
            Some(s) => {
                assert!(s.source.ends_with(&text), "{name}: the registered source does not end with its file")
            }
            None => assert!(
                ALL_SHADERS.iter().any(|s| s.source.starts_with(&text)),
                "{name} is not listed in src/gpu/shaders.rs, nor prepended to a shader"
            ),
        }
    }
}

/// What `src/gpu/shaders.rs` says the host assumes of a shader, checked against the WGSL itself by
/// naga reflection (CPU only): each compute entry point's `@workgroup_size` equals the Rust
/// constant the dispatch grids divide by, each listed struct's WGSL size equals its `#[repr(C)]`
/// Rust twin, and each listed `u32` constant has the host's value. Every compute entry point must
/// be listed, so a new one cannot go unchecked.
#[test]
fn host_workgroup_sizes_struct_sizes_and_constants_match_the_wgsl() {
    let failures: Vec<String> = ALL_SHADERS.iter().flat_map(|s| disagreements(s, s.source)).collect();
    assert!(failures.is_empty(), "host and WGSL disagree:\n{}", failures.join("\n"));
}

/// Negative control of the reflection test: drifted copies of a shader (a workgroup size, a struct
/// member, a constant) each make the same check fail.
#[test]
fn reflection_catches_a_drifted_shader() {
    let dcre = ALL_SHADERS.iter().find(|s| s.name == "dcre.wgsl").unwrap();
    assert!(disagreements(dcre, dcre.source).is_empty());
    for (from, to) in [
        ("@workgroup_size(64)", "@workgroup_size(32)"),
        ("    pad: u32,\n", "    pad: u32,\n    extra_word: u32,\n"),
        ("const TREE: u32 = 256u;", "const TREE: u32 = 128u;"),
    ] {
        let drifted = dcre.source.replacen(from, to, 1);
        assert_ne!(drifted, dcre.source, "{from} was not found");
        let found = disagreements(dcre, &drifted);
        assert_eq!(found.len(), 1, "{from} → {to}: {found:?}");
    }
}

/// The host's listed assumptions about `shader` that `source` contradicts.
fn disagreements(shader: &Shader, source: &str) -> Vec<String> {
    let mut failures = Vec::new();
    let module = naga::front::wgsl::parse_str(source).expect("parses");
    let mut compute = 0;
    for ep in &module.entry_points {
        if ep.stage != naga::ShaderStage::Compute {
            continue;
        }
        compute += 1;
        match shader.workgroup_sizes.iter().find(|(name, _)| *name == ep.name) {
            None => failures.push(format!("{}: entry point {} is not listed", shader.name, ep.name)),
            Some((_, rust)) if *rust != ep.workgroup_size => failures.push(format!(
                "{} {}: WGSL @workgroup_size {:?}, Rust {:?}",
                shader.name, ep.name, ep.workgroup_size, rust
            )),
            Some(_) => {}
        }
    }
    if compute != shader.workgroup_sizes.len() {
        failures.push(format!(
            "{}: {} compute entry points in the WGSL, {} listed",
            shader.name,
            compute,
            shader.workgroup_sizes.len()
        ));
    }
    for (name, rust_size) in shader.struct_sizes {
        let found = module.types.iter().find(|(_, ty)| {
            ty.name.as_deref() == Some(*name) && matches!(ty.inner, naga::TypeInner::Struct { .. })
        });
        match found {
            None => failures.push(format!("{}: no struct {name}", shader.name)),
            Some((_, ty)) => {
                let wgsl_size = ty.inner.size(module.to_ctx()) as usize;
                if wgsl_size != *rust_size {
                    failures.push(format!(
                        "{}: struct {name} is {wgsl_size} bytes in WGSL, {rust_size} in Rust",
                        shader.name
                    ));
                }
            }
        }
    }
    for (name, rust_value) in shader.u32_constants {
        let found = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some(*name));
        match found.map(|(_, c)| &module.global_expressions[c.init]) {
            Some(naga::Expression::Literal(naga::Literal::U32(v))) if v == rust_value => {}
            other => failures.push(format!("{}: const {name} is {other:?}, Rust {rust_value}", shader.name)),
        }
    }
    failures
}
