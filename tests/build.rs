//! Gives the `reel` binary an rpath to the libpython that pyo3 linked, so it runs the intended
//! interpreter rather than whichever `libpython3.11` the dynamic loader finds first (see
//! `usd_bridge/build.rs`).

fn main() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    if let Some(dir) = &pyo3_build_config::get().lib_dir {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
