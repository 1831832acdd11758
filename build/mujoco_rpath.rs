//! Build script shared by every package that links MuJoCo: it records the folder holding
//! `libmujoco.so` as an rpath, so binaries and test binaries find the library at run time
//! without `LD_LIBRARY_PATH` (which `.cargo/config.toml` cannot hand to test binaries).

fn main() {
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
