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
    let src = shaders::module_source("terrain.wgsl").unwrap();
    let module = naga::front::wgsl::parse_str(&src).unwrap();
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some("Frame"))
        .expect("struct Frame")
        .1;
    let size = ty.inner.size(module.to_ctx());
    assert_eq!(
        size as usize,
        std::mem::size_of::<terracover::render::FrameUniform>()
    );
}
