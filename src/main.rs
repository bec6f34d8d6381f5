//! `cubefilter`: a thin command line over the library. Flags and their mapping live in `cli/`
//! (clap types stay on the binary side); every command is a call into `cubefilter::job`.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::{Cli, Command};

fn main() -> ExitCode {
    let origin = std::time::Instant::now();
    quiet_device_select();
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
