//! Every shaders/*.wgsl, as the renderer composes it, parses and validates
//! with naga: no GPU needed, so a broken shader fails even where no snapshot
//! draws it.
#![cfg(feature = "gpu")]

use terracover::render::shaders;

#[test]
fn every_shader_validates_with_naga() {
    let modules = shaders::all_modules();
    // Every file on disk is one the renderer loads.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    on_disk.sort();
    let mut loaded: Vec<String> = modules.iter().map(|(n, _)| n.to_string()).collect();
    loaded.sort();
    assert_eq!(on_disk, loaded, "shaders/ and render::shaders disagree");
    for (name, src) in modules {
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
    }
}

#[test]
fn frame_uniform_matches_the_wgsl_struct() {
    // Every pipeline's module as compiled: each holds frame.wgsl's struct.
    for (name, src) in shaders::all_modules() {
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Frame"))
            .unwrap_or_else(|| panic!("{name}: no struct Frame"))
            .1;
        let size = ty.inner.size(module.to_ctx());
        assert_eq!(
            size as usize,
            std::mem::size_of::<terracover::render::FrameUniform>(),
            "{name}: size"
        );
        // Field by field, by name and byte offset as naga lays them out.
        let naga::TypeInner::Struct { members, .. } = &ty.inner else {
            panic!("{name}: Frame is not a struct");
        };
        let wgsl: Vec<(String, usize)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        let rust: Vec<(String, usize)> = terracover::render::frame::layout()
            .into_iter()
            .map(|(n, o)| (n.to_string(), o))
            .collect();
        assert_eq!(wgsl, rust, "{name}: FrameUniform and struct Frame differ");
    }
}
