//! The command line: flags (`args`), their value types (`values`), and one file per command
//! that maps flags to `cubefilter::job` calls and prints. Binary only.

pub mod args;
pub mod bake;
pub mod measure;
pub mod preview;
pub mod values;

use std::path::{Path, PathBuf};

use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::job::{self, Backend};
use cubefilter::{Error, Result};

/// The bundled map baked when no input is given (see assets/README.md), where the source tree
/// the binary was built from keeps it.
const BUILT_DEFAULT_INPUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.exr");

/// Where a binary copied out of its source tree looks for the bundled map, relative to its own
/// folder, in order: shipped beside it, or an installed layout (`bin/` and `share/cubefilter/`).
const BESIDE_EXECUTABLE: [&str; 2] = ["assets/default.exr", "../share/cubefilter/default.exr"];

/// The input baked when none is given: the first of `built_in` and the [`BESIDE_EXECUTABLE`]
/// paths under `exe_dir` that exists, else an error asking for an INPUT.
fn find_default_input(built_in: &Path, exe_dir: Option<&Path>) -> Result<PathBuf> {
    let beside: Vec<PathBuf> = exe_dir
        .into_iter()
        .flat_map(|dir| BESIDE_EXECUTABLE.map(|p| dir.join(p)))
        .collect();
    let mut candidates = std::iter::once(built_in.to_owned()).chain(beside.iter().cloned());
    if let Some(found) = candidates.find(|p| p.is_file()) {
        return Ok(found);
    }
    let beside: Vec<String> = beside.iter().map(|p| p.display().to_string()).collect();
    let nor_beside = if beside.is_empty() {
        String::new()
    } else {
        format!(", nor beside the executable at {}", beside.join(" or "))
    };
    Err(Error::Input {
        path: built_in.to_owned(),
        reason: format!(
            "no INPUT given, and the bundled default map is not there{nor_beside}; pass an INPUT file"
        ),
    })
}

/// The bundled map, looked up beside the running executable when the source tree is gone.
pub(crate) fn default_input() -> Result<PathBuf> {
    let exe = std::env::current_exe().ok();
    find_default_input(
        Path::new(BUILT_DEFAULT_INPUT),
        exe.as_deref().and_then(Path::parent),
    )
}

/// The default input of a bake with `inputs`: the bundled map, looked up only where there are
/// none (otherwise it goes unused, and a missing one is no error).
pub(crate) fn default_input_for(inputs: &[PathBuf]) -> Result<PathBuf> {
    if inputs.is_empty() {
        default_input()
    } else {
        Ok(PathBuf::new())
    }
}

/// The executor for `backend`, warnings to stderr. `gpu_flag` is a GPU-only flag that was
/// given (e.g. "--schedule wide"): it makes `auto` ask for the GPU, since the CPU reference
/// would ignore it.
pub(crate) fn executor(
    backend: values::BackendArg,
    options: GpuOptions,
    gpu_flag: Option<&str>,
) -> Result<Box<dyn Executor + Send>> {
    let backend = match (backend, gpu_flag) {
        (values::BackendArg::Auto, Some(_)) => Backend::Gpu,
        (b, _) => b.into(),
    };
    job::executor(backend, options, &mut |w| eprintln!("warning: {w}")).map_err(|e| {
        match (e, gpu_flag) {
            (Error::NoAdapter(why), Some(flag)) => Error::Settings(format!(
                "{flag} tunes the GPU executor, and no GPU adapter was found ({why}): install a \
                 Vulkan driver or leave {flag} out to run on the CPU reference"
            )),
            (e, _) => e,
        }
    })
}

/// A GPU-only flag with `--backend cpu` would change nothing: refuse it before any work.
pub(crate) fn check_gpu_flag(backend: values::BackendArg, flag: &str) -> Result<()> {
    if backend == values::BackendArg::Cpu {
        return Err(Error::Settings(format!(
            "{flag} tunes the GPU executor, and --backend cpu runs the CPU reference: leave one out"
        )));
    }
    Ok(())
}

/// `input`, or the bundled map when none is given.
pub(crate) fn input_or_default(input: &Option<PathBuf>) -> Result<PathBuf> {
    match input {
        Some(path) => Ok(path.clone()),
        None => default_input(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lookup order, with a scratch folder standing in for the executable's.
    #[test]
    fn default_input_is_found_in_order() {
        let root = std::env::temp_dir().join(format!("cubefilter-default-{}", std::process::id()));
        let bin = root.join("bin");
        let beside = bin.join("assets/default.exr");
        let installed = root.join("share/cubefilter/default.exr");
        for file in [&beside, &installed] {
            std::fs::create_dir_all(file.parent().unwrap()).unwrap();
            std::fs::write(file, b"").unwrap();
        }
        let gone = root.join("gone/default.exr");
        let found = |built_in: &Path, exe_dir| find_default_input(built_in, exe_dir).ok();

        assert_eq!(found(&installed, Some(&bin)), Some(installed.clone()));
        assert_eq!(found(&gone, Some(&bin)), Some(beside.clone()));
        std::fs::remove_file(&beside).unwrap();
        assert_eq!(
            found(&gone, Some(&bin)),
            Some(bin.join("../share/cubefilter/default.exr"))
        );
        std::fs::remove_file(&installed).unwrap();
        let message = find_default_input(&gone, Some(&bin))
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("pass an INPUT") && message.contains("share"),
            "{message}"
        );
        assert!(found(&gone, None).is_none());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
