//! `cubefilter preview`: the seam figure or the spheres demo, written as PNG.
use cubefilter::gpu::GpuOptions;
use cubefilter::io::SanitizeOptions;
use cubefilter::job;
use cubefilter::pictures::{preview, spheres, tone};
use cubefilter::plan::Plan;
use cubefilter::{Error, Result};

use super::args::{check_flags, settings, FilterUse, PreviewArgs};
use super::{executor, input_or_default};

pub(crate) fn run_preview(args: PreviewArgs) -> Result<()> {
    let usage = if args.spheres {
        FilterUse::Bake
    } else {
        FilterUse::SeamPreview
    };
    check_flags(&args.filter, usage)?;
    let input = input_or_default(&args.input)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    let options = preview_options(&args)?;
    let sphere_count = sphere_count(&args)?;
    let (base, _) = job::load_input(&input, args.size, &SanitizeOptions::default())?;
    let executor = executor(args.backend, GpuOptions::default(), None)?;
    if args.spheres {
        let plan = Plan::new(base.face_size, &settings)?;
        let (cube, _) = executor.bake(&base, &plan, &mut |_| {})?;
        let exposure = tone::auto_exposure(&cube.levels[0]) * 2f64.powf(args.exposure);
        let picture = spheres::render(&cube, &plan, sphere_count, args.panel, exposure)?;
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

/// `--sphere-count`, checked: it shapes the `--spheres` picture only.
fn sphere_count(args: &PreviewArgs) -> Result<u32> {
    match (args.spheres, args.sphere_count) {
        (false, Some(_)) => Err(Error::Settings(
            "--sphere-count sets the row of --spheres: add --spheres or leave --sphere-count out"
                .into(),
        )),
        (true, Some(n)) if n == 0 || n > 32 => Err(Error::Settings(format!(
            "--sphere-count {n} is outside 1..=32"
        ))),
        (_, n) => Ok(n.unwrap_or(6)),
    }
}

/// The preview's camera and panels, checked; the seam figure's camera flags with `--spheres`
/// (which looks at its spheres head-on) would change nothing.
fn preview_options(args: &PreviewArgs) -> Result<preview::PreviewOptions> {
    let defaults = preview::PreviewOptions::default();
    if args.spheres {
        let given = [
            args.level_sizes.as_ref().map(|_| "--level-sizes"),
            args.look.as_ref().map(|_| "--look"),
            args.fov.map(|_| "--fov"),
        ];
        if let Some(flag) = given.into_iter().flatten().next() {
            return Err(Error::Settings(format!(
                "{flag} shapes the seam figure; --spheres draws every sphere head-on from its \
                 roughness's level: leave {flag} out or drop --spheres"
            )));
        }
    }
    if args.panel == 0 || args.panel > 4096 {
        return Err(Error::Settings(format!(
            "--panel {} is outside 1..=4096 pixels",
            args.panel
        )));
    }
    let fov = args.fov.unwrap_or(defaults.fov_deg);
    if !(fov > 0.0 && fov < 180.0) {
        return Err(Error::Settings(format!(
            "--fov {fov} is outside (0, 180) degrees"
        )));
    }
    let look = match args.look.as_deref() {
        None => defaults.look,
        Some(&[x, y, z]) => [x, y, z],
        Some(_) => return Err(Error::Settings("--look takes three numbers, x,y,z".into())),
    };
    if look.iter().all(|&c| c == 0.0) || look.iter().any(|c| !c.is_finite()) {
        return Err(Error::Settings(
            "--look needs a finite, non-zero direction".into(),
        ));
    }
    Ok(preview::PreviewOptions {
        level_sizes: args.level_sizes.clone().unwrap_or(defaults.level_sizes),
        panel_px: args.panel,
        look,
        fov_deg: fov,
        exposure_ev: args.exposure,
    })
}
