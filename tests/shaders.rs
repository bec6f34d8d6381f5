//! Every assembled WGSL module validates with naga, and Rust↔WGSL uniform layouts match.
//! No GPU needed.

use cubefilter::gpu::fixup::FixupParams;
use cubefilter::gpu::gather::{GatherParams, FLAG_IDS, KERNEL_IDS};
use cubefilter::gpu::reduce::ReduceParams;
use cubefilter::gpu::sh::ShParams;
use cubefilter::gpu::shaders;
use cubefilter::gpu::weight::WeightParams;

#[test]
fn every_module_validates() {
    for (name, source) in shaders::modules() {
        if let Err(diagnostic) = shaders::validate(name, &source) {
            panic!("{name}.wgsl does not validate:\n{diagnostic}");
        }
    }
}

/// (member name, offset) pairs and the size of a WGSL struct, from naga's layouter.
fn wgsl_layout(module_name: &str, struct_name: &str) -> (Vec<(String, u32)>, u32) {
    let source = shaders::modules()
        .into_iter()
        .find(|(n, _)| *n == module_name)
        .expect("module exists")
        .1;
    let (module, _) = shaders::validate(module_name, &source).expect("validates");
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layouts");
    for (handle, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(struct_name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                let m = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect();
                assert_eq!(layouter[handle].size, *span);
                return (m, *span);
            }
        }
    }
    panic!("struct {struct_name} not found in {module_name}");
}

macro_rules! rust_offsets {
    ($ty:ty, $($field:ident),* $(,)?) => {
        vec![$((stringify!($field).to_string(), std::mem::offset_of!($ty, $field) as u32)),*]
    };
}

#[test]
fn gather_params_layout_matches_wgsl() {
    let (wgsl, size) = wgsl_layout("gather", "GatherParams");
    let rust = rust_offsets!(
        GatherParams,
        src_size,
        dst_size,
        row_offset,
        row_count,
        flags,
        face_first,
        region_whole,
        chunk_index,
        chunk_taps,
        direction_mode,
        dst_base,
        src_base,
        chord2_max,
        inv_half_angle,
        cosine_power,
        gauss_k,
        region_sin,
        region_sin2,
        region_cos,
        lobe_integral,
        series,
        src_row_first,
        src_row_end,
        col_offset,
        col_count,
        ramp,
        probe_runs,
        probe_run_rows,
        probe_run_base,
        _pad_probe,
    );
    assert_eq!(
        wgsl, rust,
        "GatherParams members differ between Rust and WGSL"
    );
    assert_eq!(size as usize, std::mem::size_of::<GatherParams>());
}

#[test]
fn weight_params_layout_matches_wgsl() {
    let (wgsl, size) = wgsl_layout("weight", "WeightParams");
    let rust = rust_offsets!(
        WeightParams,
        first,
        end,
        solid_angle,
        face_size,
        base,
        _pad2,
        _pad3,
        _pad4
    );
    assert_eq!(wgsl, rust);
    assert_eq!(size as usize, std::mem::size_of::<WeightParams>());
}

#[test]
fn fixup_params_layout_matches_wgsl() {
    let (wgsl, size) = wgsl_layout("fixup", "FixupParams");
    let rust = rust_offsets!(
        FixupParams,
        face_size,
        band_texels,
        pull,
        hermite,
        row_first,
        row_end,
        base,
        _pad
    );
    assert_eq!(
        wgsl, rust,
        "FixupParams members differ between Rust and WGSL"
    );
    assert_eq!(size as usize, std::mem::size_of::<FixupParams>());
}

#[test]
fn reduce_params_layout_matches_wgsl() {
    let (wgsl, size) = wgsl_layout("reduce", "ReduceParams");
    let rust = rust_offsets!(
        ReduceParams,
        child_size,
        row_first,
        row_end,
        child_base,
        parent_base,
        _pad0,
        _pad1,
        _pad2
    );
    assert_eq!(wgsl, rust);
    assert_eq!(size as usize, std::mem::size_of::<ReduceParams>());
}

#[test]
fn sh_params_layout_matches_wgsl() {
    let (wgsl, size) = wgsl_layout("sh", "ShParams");
    let rust = rust_offsets!(
        ShParams,
        texel_count,
        order,
        groups_x,
        first,
        base,
        face_size,
        _pad0,
        _pad1
    );
    assert_eq!(wgsl, rust);
    assert_eq!(size as usize, std::mem::size_of::<ShParams>());
}

/// The module `name`, parsed and validated.
fn module(name: &str) -> naga::Module {
    let source = shaders::modules()
        .into_iter()
        .find(|(n, _)| *n == name)
        .expect("module exists")
        .1;
    shaders::validate(name, &source).expect("validates").0
}

#[test]
fn workgroup_sizes_match_wgsl() {
    let registry = shaders::entry_points();
    for (name, _) in shaders::modules() {
        let m = module(name);
        // Every entry point of the module is one the Rust side knows, with its size.
        for ep in &m.entry_points {
            let known = registry
                .iter()
                .find(|(module, entry, _)| *module == name && *entry == ep.name)
                .unwrap_or_else(|| {
                    panic!(
                        "{name}.wgsl: entry point {} is not in gpu::shaders::entry_points()",
                        ep.name
                    )
                });
            assert_eq!(
                ep.workgroup_size, known.2,
                "{name}.wgsl {}: @workgroup_size",
                ep.name
            );
        }
    }
    for (module_name, entry, _) in &registry {
        assert!(
            module(module_name)
                .entry_points
                .iter()
                .any(|e| e.name == *entry),
            "{module_name}.wgsl has no entry point {entry}"
        );
    }
}

#[test]
fn kernel_ids_and_flags_match_wgsl() {
    let m = module("gather");
    for (name, id) in KERNEL_IDS.into_iter().chain(FLAG_IDS) {
        let (_, c) = m
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("gather.wgsl has no constant {name}"));
        match m.global_expressions[c.init] {
            naga::Expression::Literal(naga::Literal::U32(v)) => assert_eq!(v, id, "{name}"),
            ref e => panic!("{name} is not a u32 literal: {e:?}"),
        }
    }
}
