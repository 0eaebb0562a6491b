//! The `reel` program, built inside the test crate (as `reel-e2e`, so its file does not collide
//! with pipeline's `reel`) so the end-to-end tests can run the real command line
//! (`CARGO_BIN_EXE_reel-e2e`); the same `pipeline::main` as the shipped binary.

fn main() -> std::process::ExitCode {
    pipeline::main()
}
