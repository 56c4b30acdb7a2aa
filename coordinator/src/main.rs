//! `tuftsweep`: the user-facing binary. Parse, install logging, run, map the error to an exit
//! code (2 for bad input, 1 for anything else).

use clap::Parser;

mod bench_cmd;
mod case_cmd;
mod cli;
mod compare_cmd;
mod dispatch;
mod input;
mod lcp_cmd;
mod parallel;
mod report;
mod run_cmd;
mod slurm_cmd;
mod snapshot;
mod study;
mod trends_cmd;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    // Colours only for a terminal: a log file or a Slurm task's log gets plain text.
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let logs = tracing_subscriber::fmt().with_writer(std::io::stderr).with_ansi(ansi).with_env_filter(filter);
    match args.log_format {
        cli::LogFormat::Text => logs.init(),
        cli::LogFormat::Json => logs.json().init(),
    }
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The chain, outermost first, without the BadInput marker itself.
            let bad_input = e.chain().any(|c| c.is::<input::BadInput>());
            let parts: Vec<String> = e.chain().filter(|c| !c.is::<input::BadInput>()).map(|c| c.to_string()).collect();
            eprintln!("error: {}", parts.join(": "));
            std::process::ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}
