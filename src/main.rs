//! The `demhom` binary: parses the command line, runs it, prints errors on one line.

use clap::Parser;

fn main() {
    let cli = demhom::app::cli::Cli::parse();
    match demhom::app::cli::run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
