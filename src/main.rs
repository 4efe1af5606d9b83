//! The `bgc` command: see the library's [`bgc::main`].

fn main() -> std::process::ExitCode {
    bgc::main()
}
