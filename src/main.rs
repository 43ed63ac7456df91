//! The `sweeppose` command: parses arguments, calls the library, prints, and
//! maps failures to a non-zero exit code. All work is in the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
