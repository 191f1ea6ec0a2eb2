//! `idmp`: the command-line front end. Arguments are validated into a task
//! once ([`cli::args`]); `main` only dispatches it.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    cli::install_interrupt_handler();
    match cli::args::Cli::parse().validate().and_then(cli::dispatch) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(cli::exit_code(&error))
        }
    }
}
