//! The `hortbench` binary: parses arguments, calls the library, maps the
//! outcome to an exit code ([`hortbench::cli::exit`]: 0 clean, 1 a negative
//! answer, 2 a usage, I/O or configuration error, 3 a finished run with
//! missing or invalid samples).

use clap::Parser;

#[global_allocator]
static ALLOCATOR: hortbench::Allocator = hortbench::Allocator;

fn main() {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`hortbench … |
    // head`) would panic; restore the default: the process ends quietly, as
    // every Unix filter does.
    #[cfg(unix)]
    // SAFETY: called before any thread starts; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = hortbench::cli::Cli::parse();
    let code = match hortbench::cli::dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hortbench: error: {}", hortbench::error::chain(&e));
            hortbench::cli::exit::ERROR
        }
    };
    std::process::exit(code);
}
