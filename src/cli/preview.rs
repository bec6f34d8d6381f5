//! `cubefilter preview`: the seam figure or the spheres demo, written as PNG.
use cubefilter::gpu::GpuOptions;
use cubefilter::io::SanitizeOptions;
use cubefilter::job;
use cubefilter::pictures::{preview, spheres, tone};
use cubefilter::plan::Plan;
use cubefilter::{Error, Result};

use super::args::{check_flags, settings, PreviewArgs};
use super::{executor, input_or_default};

pub(crate) fn run_preview(args: PreviewArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = input_or_default(&args.input)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    let options = preview_options(&args)?;
    let (base, _) = job::load_input(&input, args.size, &SanitizeOptions::default())?;
    let executor = executor(args.backend, GpuOptions::default())?;
    if args.spheres {
        if args.sphere_count == 0 || args.sphere_count > 32 {
            return Err(Error::Settings(format!(
                "--sphere-count {} is outside 1..=32",
                args.sphere_count
            )));
        }
        let plan = Plan::new(base.face_size, &settings)?;
        let (cube, _) = executor.bake(&base, &plan, &mut |_| {})?;
        let exposure = tone::auto_exposure(&cube.levels[0]) * 2f64.powf(args.exposure);
        let picture = spheres::render(&cube, &plan, args.sphere_count, args.panel, exposure)?;
        picture.write_png(&args.output)?;
        println!(
            "wrote {} ({}×{}): spheres of roughness 0…1, {} levels of {}² on {}",
            args.output.display(),
            picture.width,
            picture.height,
            cube.levels.len(),
            base.face_size,
            executor.name()
        );
        return Ok(());
    }
    eprintln!(
        "baking {} ({}² cube) with and without fixup on {}",
        input.display(),
        base.face_size,
        executor.name()
    );
    let (picture, levels) = preview::preview(executor.as_ref(), &base, &settings, &options)?;
    picture.write_png(&args.output)?;
    println!("seam metric (largest / mean step across an edge, relative to the level mean):");
    for (size, stats) in preview::seam_table(&levels) {
        let [a, b, c] = stats.map(|s| format!("{:.4} / {:.4}", s.max_relative, s.mean_relative));
        println!("  {size}×{size}: no filtering {a}, filtered {b}, filtered + fixup {c}");
    }
    println!(
        "wrote {} ({}×{}): columns no filtering / filtered / filtered + fixup; per level, rows per-face sampler / seamless sampler",
        args.output.display(),
        picture.width,
        picture.height
    );
    Ok(())
}

/// The preview's camera and panels, checked.
fn preview_options(args: &PreviewArgs) -> Result<preview::PreviewOptions> {
    if args.panel == 0 || args.panel > 4096 {
        return Err(Error::Settings(format!(
            "--panel {} is outside 1..=4096 pixels",
            args.panel
        )));
    }
    if !(args.fov > 0.0 && args.fov < 180.0) {
        return Err(Error::Settings(format!(
            "--fov {} is outside (0, 180) degrees",
            args.fov
        )));
    }
    let look = match args.look[..] {
        [x, y, z] => [x, y, z],
        _ => return Err(Error::Settings("--look takes three numbers, x,y,z".into())),
    };
    if look.iter().all(|&c| c == 0.0) || look.iter().any(|c| !c.is_finite()) {
        return Err(Error::Settings(
            "--look needs a finite, non-zero direction".into(),
        ));
    }
    Ok(preview::PreviewOptions {
        level_sizes: args.level_sizes.clone(),
        panel_px: args.panel,
        look,
        fov_deg: args.fov,
        exposure_ev: args.exposure,
    })
}
