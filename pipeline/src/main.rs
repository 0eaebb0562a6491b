//! `reel`: Reel's command line. See [`pipeline::main`].

fn main() -> std::process::ExitCode {
    pipeline::main()
}
