//! `cubefilter`: a thin command line over the library. Flags and their mapping live in `cli/`
//! (clap types stay on the binary side); every command is a call into `cubefilter::job`.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(a) => cli::bake::run_bake(a),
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
