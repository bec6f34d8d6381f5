//! `cubefilter`: a thin command line over the library. Flags and their mapping live in `cli/`
//! (clap types stay on the binary side); every command is a call into `cubefilter::job`.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::{Cli, Command};

fn main() -> ExitCode {
    let origin = std::time::Instant::now();
    quiet_device_select();
    skip_drivers_without_devices();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(a) => cli::bake::run_bake(a, origin),
        Command::Bench(a) => cli::measure::run_bench(a),
        Command::Tradeoff(a) => cli::measure::run_tradeoff(a),
        Command::Preview(a) => cli::preview::run_preview(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Turns off Mesa's device-select Vulkan layer unless the user set `NODEVICE_SELECT`: cubefilter
/// picks its adapter itself (`WGPU_ADAPTER_NAME`, else discrete first), and the layer only asks
/// the display server which device to put first — printing "error: XDG_RUNTIME_DIR is invalid
/// or not set" twice on every run where there is none (CI, ssh). Set here, before any thread.
fn quiet_device_select() {
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

/// The Vulkan drivers of Mesa (and AMD's own) that reach their GPU only through a DRM render
/// node (/dev/dri/renderD*), by the loader's manifest names: where there is none, they find no
/// device, but the loader still loads each (and relocates it) to ask. Not NVIDIA's (its own
/// device files) nor Dozen's (WSL's /dev/dxg), nor lavapipe.
const RENDER_NODE_DRIVERS: &str = "*intel*,*radeon*,*nouveau*,*freedreno*,*panfrost*,\
                                   *broadcom*,*asahi*,*powervr*,*virtio*,amd_icd*";

/// Tells the Vulkan loader (`VK_LOADER_DRIVERS_DISABLE`, loader 1.3.234 and later; older ones
/// ignore it) to leave out the drivers of [`RENDER_NODE_DRIVERS`] where the machine has no
/// render node, as in CI and containers without a GPU, unless the user chose drivers
/// themselves. Here (four Mesa drivers installed, lavapipe the one that finds a device) opening
/// the device went from 53 to 43 ms (medians of twelve alternating 256² bakes). Set here,
/// before any thread.
fn skip_drivers_without_devices() {
    let dev_dri = std::fs::read_dir("/dev/dri").map_or(Vec::new(), |entries| {
        entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect()
    });
    let chosen = [
        "VK_LOADER_DRIVERS_SELECT",
        "VK_LOADER_DRIVERS_DISABLE",
        "VK_DRIVER_FILES",
        "VK_ICD_FILENAMES",
        "VK_ADD_DRIVER_FILES",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some());
    if let Some(disabled) = drivers_to_skip(&dev_dri, chosen) {
        std::env::set_var("VK_LOADER_DRIVERS_DISABLE", disabled);
    }
}

/// The drivers to leave out given the entries of /dev/dri (none where it is missing) and
/// whether the user chose drivers: those of [`RENDER_NODE_DRIVERS`] where no entry is a render
/// node and the user chose none, else none.
fn drivers_to_skip(dev_dri: &[String], user_chose: bool) -> Option<&'static str> {
    let render_node = dev_dri.iter().any(|name| name.starts_with("renderD"));
    (!render_node && !user_chose && cfg!(target_os = "linux")).then_some(RENDER_NODE_DRIVERS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The render-node drivers are left out only where no render node exists and the user
    /// chose no drivers; a card node alone (a display without render nodes) is not one.
    #[test]
    fn drivers_are_skipped_only_without_render_nodes_or_a_choice() {
        let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let linux = cfg!(target_os = "linux");
        assert_eq!(drivers_to_skip(&[], false).is_some(), linux);
        assert_eq!(drivers_to_skip(&names(&["card0"]), false).is_some(), linux);
        assert_eq!(
            drivers_to_skip(&names(&["card0", "renderD128"]), false),
            None
        );
        assert_eq!(drivers_to_skip(&[], true), None);
        let skipped = RENDER_NODE_DRIVERS.split(',').collect::<Vec<_>>();
        assert!(skipped
            .iter()
            .all(|g| !g.contains("lvp") && !g.contains("nvidia")));
        assert!(skipped
            .iter()
            .all(|g| !g.trim().is_empty() && g.trim() == *g));
    }
}
