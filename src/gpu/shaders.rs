//! WGSL sources: one file per pass in `shaders/`, each prepended with the shared `cube.wgsl`.

/// Shared helpers (face basis, texel ↔ direction). Mirrors src/geometry/cube.rs.
pub const CUBE_WGSL: &str = include_str!("../../shaders/cube.wgsl");
/// The angular-extent gather pass. Mirrors src/reference/gather.rs.
pub const GATHER_WGSL: &str = include_str!("../../shaders/gather.wgsl");
/// Multiplies a source level by its texels' solid angles, once per source level.
pub const WEIGHT_WGSL: &str = include_str!("../../shaders/weight.wgsl");
/// One level of the source pyramid. Mirrors src/reference/reduce.rs.
pub const REDUCE_WGSL: &str = include_str!("../../shaders/reduce.wgsl");
/// The edge seam fixup pass. Mirrors src/reference/fixup.rs.
pub const FIXUP_WGSL: &str = include_str!("../../shaders/fixup.wgsl");
/// Spherical-harmonic projection partial sums. Mirrors src/reference/sh.rs.
pub const SH_WGSL: &str = include_str!("../../shaders/sh.wgsl");

/// Every assembled module, by name: what the pipelines compile and what the tests validate.
pub fn modules() -> Vec<(&'static str, String)> {
    vec![
        ("gather", assemble(GATHER_WGSL)),
        ("weight", assemble(WEIGHT_WGSL)),
        ("fixup", assemble(FIXUP_WGSL)),
        ("reduce", assemble(REDUCE_WGSL)),
        ("sh", assemble(SH_WGSL)),
    ]
}

/// Every entry point the Rust side dispatches, by module, with the workgroup size it assumes
/// (tests/shaders.rs checks each against the WGSL's `@workgroup_size`).
pub fn entry_points() -> Vec<(&'static str, &'static str, [u32; 3])> {
    let mut all = Vec::new();
    all.extend(
        super::gather::ENTRY_POINTS
            .iter()
            .map(|e| ("gather", e.0, e.2)),
    );
    all.extend(
        super::gather::PROBE_ENTRY_POINTS
            .iter()
            .map(|e| ("gather", e.0, e.1)),
    );
    all.extend(
        super::weight::ENTRY_POINTS
            .iter()
            .map(|e| ("weight", e.0, e.1)),
    );
    all.extend(
        super::fixup::ENTRY_POINTS
            .iter()
            .map(|e| ("fixup", e.0, e.1)),
    );
    all.extend(
        super::reduce::ENTRY_POINTS
            .iter()
            .map(|e| ("reduce", e.0, e.1)),
    );
    all.extend(super::sh::ENTRY_POINTS.iter().map(|e| ("sh", e.0, e.1)));
    all
}

/// A pass's full source: the shared helpers, then the pass.
pub fn assemble(pass: &str) -> String {
    format!("{CUBE_WGSL}\n{pass}")
}

/// Parses and validates a module with naga, returning its IR and layout info, or naga's
/// span-annotated diagnostic.
pub fn validate(
    name: &str,
    source: &str,
) -> Result<(naga::Module, naga::valid::ModuleInfo), String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| e.emit_to_string_with_path(source, name))?;
    let info = validator()
        .validate(&module)
        .map_err(|e| e.emit_to_string_with_path(source, name))?;
    Ok((module, info))
}

/// A validator with every check and capability (a device's own capabilities are checked by
/// wgpu when it builds a module).
pub fn validator() -> naga::valid::Validator {
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
}
