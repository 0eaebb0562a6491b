//! The `reel` program, built inside the test crate so the end-to-end tests can run the real
//! command line (`CARGO_BIN_EXE_reel`); identical to `pipeline`'s binary.

fn main() -> std::process::ExitCode {
    pipeline::main()
}
