//! The `hortbench` binary: parses arguments, calls the library, maps the
//! outcome to an exit code (0 clean, 2 a sample failed or an error).

use clap::Parser;

#[global_allocator]
static ALLOCATOR: hortbench::Allocator = hortbench::Allocator;

fn main() {
    let cli = hortbench::cli::Cli::parse();
    let code = match hortbench::cli::dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hortbench: error: {:#}", anyhow::Error::from(e));
            2
        }
    };
    std::process::exit(code);
}
