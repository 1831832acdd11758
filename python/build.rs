//! Build script of the Python extension. Unlike the binaries and tests (see
//! `build/mujoco_rpath.rs`), the extension must carry no path of the build machine: it is
//! installed from a wheel into any environment, beside MuJoCo's own wheel, whose
//! `site-packages/mujoco/` holds `libmujoco.so.<version>`. Its runpath points there relative to
//! the extension's own folder (`site-packages/m4diffuser/`); `m4diffuser/_mujoco_library.py`
//! loads the library from the installed `mujoco` package as well, for editable installs.

fn main() {
    println!("cargo:rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN/../mujoco");
}
