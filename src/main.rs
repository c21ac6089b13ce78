//! The `svocast` command: a thin shell over [`svocast::cli`].
fn main() -> std::process::ExitCode {
    svocast::cli::main()
}
