//! The `cellflow` command line: see [`cellflow::cli`].

fn main() -> std::process::ExitCode {
    cellflow::cli::main()
}
