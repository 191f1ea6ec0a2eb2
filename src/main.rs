//! `idmp`: the command-line front end. Arguments are validated into a task
//! once ([`cli::args`]); `main` only dispatches it.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // A closed stdout (`idmp stability | head -1`) ends the process quietly,
    // as for any Unix filter, instead of a panic in println!.
    // SAFETY: restoring the default disposition of SIGPIPE at start-up,
    // before any thread exists.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let interrupt = cli::install_interrupt_handler();
    let args = cli::args::Cli::parse();
    cli::output::set(if args.quiet {
        cli::output::Verbosity::Quiet
    } else if args.verbose {
        cli::output::Verbosity::Verbose
    } else {
        cli::output::Verbosity::Normal
    });
    match args
        .validate()
        .and_then(|task| cli::dispatch(task, &interrupt))
    {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            // The chain, each cause once (a message often quotes its cause).
            let mut message = error.to_string();
            for cause in error.chain().skip(1) {
                let cause = cause.to_string();
                if !message.contains(&cause) {
                    message = format!("{message}: {cause}");
                }
            }
            eprintln!("error: {message}");
            ExitCode::from(cli::exit_code(&error, &interrupt))
        }
    }
}
