//! The `shopfloor` binary: see `shopfloor --help` and the README.

fn main() -> std::process::ExitCode {
    shopfloor_cli::main_entry(shopfloor::cli_setup())
}
