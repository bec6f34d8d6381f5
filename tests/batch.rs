//! Batch baking: `cubefilter bake a.exr b.hdr … --out-dir DIR` bakes every input on one
//! executor and writes exactly what single bakes of the same inputs write.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{cubefilter, run_ok, scratch};
use cubefilter::io::{
    cube_to_image, encode_dds, write_exr, write_hdr, Image, LatLongConvention, Layout, OutputFormat,
};
use cubefilter::{CubeLevel, Cubemap};

/// `cubefilter bake ARGS… EXTRA…`, which must succeed.
fn bake(args: &[&Path], extra: &[&str]) -> Output {
    run_ok(cubefilter().arg("bake").args(args).args(extra))
}

/// One input of each kind: lat-long EXR, vertical-cross HDR, six face files, a DDS cube.
fn inputs(dir: &Path) -> Vec<PathBuf> {
    let n = 8;
    let cube = CubeLevel::from_fn(n, |face, x, y| {
        [
            1.0 + face as f32,
            1.0 + x as f32 * 0.5,
            1.0 + y as f32 * 0.25,
            1.0,
        ]
    });
    let mut map = Image::new(32, 16);
    for y in 0..16 {
        for x in 0..32 {
            map.set(x, y, [1.0 + x as f32, 2.0 + y as f32, 3.0, 1.0]);
        }
    }
    let latlong = dir.join("sky.exr");
    write_exr(&latlong, &map).unwrap();
    let cross = dir.join("studio.hdr");
    write_hdr(
        &cross,
        &cube_to_image(&cube, Layout::VerticalCross, LatLongConvention::Gltf),
    )
    .unwrap();
    for (face, name) in ["px", "nx", "py", "ny", "pz", "nz"].iter().enumerate() {
        let image = Image {
            width: n,
            height: n,
            pixels: cube.face(face).to_vec(),
        };
        write_exr(&dir.join(format!("probe_{name}.exr")), &image).unwrap();
    }
    let dds = dir.join("old.dds");
    std::fs::write(
        &dds,
        encode_dds(&Cubemap::from_level(cube), OutputFormat::Rgba32Float)
            .unwrap()
            .0,
    )
    .unwrap();
    vec![latlong, cross, dir.join("probe_{face}.exr"), dds]
}

#[test]
fn batch_writes_what_single_bakes_write() {
    let dir = scratch("same-as-single");
    let inputs = inputs(&dir);
    let batch_dir = dir.join("batch");
    let refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let run = bake(
        &refs,
        &[
            "--out-dir",
            batch_dir.to_str().unwrap(),
            "--format",
            "rgb9e5",
        ],
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("baked 4 of 4 inputs"), "{stdout}");
    let stderr = String::from_utf8_lossy(&run.stderr);
    // One executor: at most one fallback warning however many inputs there are.
    assert!(stderr.matches("falling back").count() <= 1, "{stderr}");
    assert_eq!(stderr.matches("baking ").count(), 4, "{stderr}");

    for (input, stem) in inputs.iter().zip(["sky", "studio", "probe", "old"]) {
        let single = dir.join(format!("single-{stem}.ktx2"));
        bake(
            &[input],
            &["-o", single.to_str().unwrap(), "--format", "rgb9e5"],
        );
        let batched = batch_dir.join(format!("{stem}.ktx2"));
        assert_eq!(
            std::fs::read(&batched).unwrap(),
            std::fs::read(&single).unwrap(),
            "{}: the batch output differs from a single bake",
            input.display()
        );
        let report: serde_json::Value = serde_json::from_slice(
            &std::fs::read(batch_dir.join(format!("{stem}.ktx2.report.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(report["input"]["path"], input.display().to_string());
        assert_eq!(report["encode"]["format"], "rgb9e5");
    }
    let layouts: Vec<String> = ["sky", "studio", "probe", "old"]
        .iter()
        .map(|stem| {
            let r: serde_json::Value = serde_json::from_slice(
                &std::fs::read(batch_dir.join(format!("{stem}.ktx2.report.json"))).unwrap(),
            )
            .unwrap();
            r["input"]["layout"].as_str().unwrap().to_string()
        })
        .collect();
    assert_eq!(layouts, ["latlong", "vertical-cross", "faces", "cube"]);
}

#[test]
fn batch_into_other_containers_with_previews() {
    let dir = scratch("containers");
    let inputs = inputs(&dir);
    let refs: Vec<&Path> = inputs[..2].iter().map(PathBuf::as_path).collect();
    let dds_dir = dir.join("dds");
    bake(
        &refs,
        &[
            "--out-dir",
            dds_dir.to_str().unwrap(),
            "--container",
            "dds",
            "--format",
            "rg11b10f",
            "--png",
        ],
    );
    for stem in ["sky", "studio"] {
        let bytes = std::fs::read(dds_dir.join(format!("{stem}.dds"))).unwrap();
        let dds = ddsfile::Dds::read(&bytes[..]).unwrap();
        assert_eq!(
            dds.get_dxgi_format(),
            Some(ddsfile::DxgiFormat::R11G11B10_Float)
        );
        assert_eq!(dds.get_num_array_layers(), 6);
        for k in 0..dds.get_num_mipmap_levels() {
            assert!(
                dds_dir.join(format!("{stem}.dds.level{k}.png")).exists(),
                "{stem} level {k}"
            );
        }
    }
    let exr_dir = dir.join("exr");
    bake(
        &refs,
        &[
            "--out-dir",
            exr_dir.to_str().unwrap(),
            "--container",
            "exr",
            "--out-layout",
            "vertical-strip",
        ],
    );
    for stem in ["sky", "studio"] {
        let levels = cubefilter::io::read_exr_levels(&exr_dir.join(format!("{stem}.exr"))).unwrap();
        assert_eq!((levels[0].width, levels[0].height), (8, 48), "{stem}");
    }
}
