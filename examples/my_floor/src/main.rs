//! `my_floor`: the whole `shopfloor` command line with this crate's sensor, policy and fusion
//! network (see the crate docs). `cargo run -p my_floor -- --help`.

fn main() -> std::process::ExitCode {
    shopfloor_cli::main_entry(my_floor::setup())
}
