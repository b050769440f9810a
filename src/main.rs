//! `fhsim`: thin command-line glue over the library (see `cli/`).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
