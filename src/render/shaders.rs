//! Every WGSL source, loaded in one place. WGSL has no includes, so each
//! pipeline's module is `frame.wgsl` (the shared uniform) followed by its own file.

/// The shared frame uniform and helpers.
pub const FRAME: &str = include_str!("../../shaders/frame.wgsl");

/// (file name, source) of each pipeline's own shader.
pub const PIPELINES: [(&str, &str); 3] = [
    ("terrain.wgsl", include_str!("../../shaders/terrain.wgsl")),
    ("lines.wgsl", include_str!("../../shaders/lines.wgsl")),
    ("points.wgsl", include_str!("../../shaders/points.wgsl")),
];

/// The full module of pipeline shader `name`, or None for an unknown name.
pub fn module_source(name: &str) -> Option<String> {
    PIPELINES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| format!("{FRAME}\n{s}"))
}

/// Every module as compiled, `frame.wgsl` alone first: what the naga test validates.
pub fn all_modules() -> Vec<(&'static str, String)> {
    let mut v = vec![("frame.wgsl", FRAME.to_string())];
    for (n, s) in PIPELINES {
        v.push((n, format!("{FRAME}\n{s}")));
    }
    v
}

pub(crate) fn create(device: &wgpu::Device, name: &str) -> wgpu::ShaderModule {
    let src = module_source(name).unwrap_or_else(|| panic!("no shader {name}"));
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    })
}
