//! Every shader parses and validates with naga (no GPU needed), and each
//! uniform/storage struct has the same size in WGSL as its `#[repr(C)]` twin.

use omni_keeper::moments::RowSums;
use omni_keeper::render::{EnvGpu, FeatureGpu, Params, SHADER_SOURCE, WORKGROUP};
use wgpu::naga;

fn module() -> (naga::Module, naga::valid::ModuleInfo) {
    let module =
        naga::front::wgsl::parse_str(SHADER_SOURCE).unwrap_or_else(|e| panic!("{}", e.emit_to_string(SHADER_SOURCE)));
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(SHADER_SOURCE)));
    (module, info)
}

fn wgsl_size(module: &naga::Module, name: &str) -> u32 {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let (handle, _) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("struct {name} not in the shader"));
    layouter[handle].size
}

#[test]
fn omni_shader_validates() {
    module();
}

#[test]
fn struct_sizes_match_rust() {
    let (m, _) = module();
    assert_eq!(wgsl_size(&m, "Params") as usize, size_of::<Params>(), "Params");
    assert_eq!(wgsl_size(&m, "Env") as usize, size_of::<EnvGpu>(), "Env");
    assert_eq!(wgsl_size(&m, "Feature") as usize, size_of::<FeatureGpu>(), "Feature");
    assert_eq!(wgsl_size(&m, "RowSums") as usize, size_of::<RowSums>(), "RowSums");
}

#[test]
fn workgroup_sizes_match_rust() {
    let (m, _) = module();
    assert!(m.entry_points.len() >= 4, "render_image, render_features, render_image_features, reduce_features");
    for e in &m.entry_points {
        assert_eq!(e.workgroup_size, [WORKGROUP, 1, 1], "entry point {}", e.name);
    }
}
