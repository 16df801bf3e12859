//! Every WGSL file parses and validates with naga, on the CPU (no adapter needed). All failures are
//! reported at once.

use relocbench::gpu::ALL_SHADERS;
use relocbench::wgpu::naga;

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

#[test]
fn every_shader_file_is_registered() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".wgsl") {
            assert!(ALL_SHADERS.iter().any(|s| s.name == name), "{name} is not listed in src/gpu/shaders.rs");
        }
    }
}
