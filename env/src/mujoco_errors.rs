//! MuJoCo's fatal errors during stepping as Rust errors instead of a process exit.
//!
//! MuJoCo reports a fatal error (an arena out of memory, say) through `mju_error`, whose
//! default handler prints the message and exits the process, the Python interpreter included.
//! The handler installed here unwinds out of MuJoCo instead, as MuJoCo's own Python bindings
//! do with a C++ exception, when the error happens inside [`step`] or [`forward`]: those call
//! MuJoCo through declarations that allow unwinding ("C-unwind") and catch it at the call,
//! returning [`EnvError::Mujoco`]. An error anywhere else keeps MuJoCo's behaviour (the message,
//! then exit), since unwinding through a call declared without unwinding is undefined.
//! Warnings go to `tracing` rather than stderr.

use std::cell::Cell;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::Once;

use mujoco_rs::mujoco_c::{mjData, mjModel};

use crate::error::{EnvError, Result};

/// The payload the error handler unwinds with.
struct MujocoFatal(String);

static INSTALL: Once = Once::new();

thread_local! {
    /// Whether this thread is inside a call that catches MuJoCo's unwinding errors.
    static GUARDED: Cell<bool> = const { Cell::new(false) };
}

// The two MuJoCo entry points, declared so that an unwind may leave them (the bindings declare
// them "C", through which unwinding is undefined and may skip the catching frame).
unsafe extern "C-unwind" {
    #[link_name = "mj_step"]
    fn mj_step_unwinding(m: *const mjModel, d: *mut mjData);
    #[link_name = "mj_forward"]
    fn mj_forward_unwinding(m: *const mjModel, d: *mut mjData);
}

/// Unwinds out of `mju_error` with its message inside a guarded call (`resume_unwind` rather
/// than `panic!`: no panic hook runs, so nothing is printed for an error the caller handles);
/// elsewhere prints it and exits, as MuJoCo's default handler does.
extern "C-unwind" fn on_error(message: *const c_char) {
    // SAFETY: MuJoCo passes a NUL-terminated message that lives for the call.
    let text = unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned();
    if GUARDED.get() {
        resume_unwind(Box::new(MujocoFatal(text)));
    }
    eprintln!("ERROR: {text}");
    std::process::exit(1);
}

/// Sends a MuJoCo warning to the log; it must not unwind (MuJoCo continues after it).
extern "C" fn on_warning(message: *const c_char) {
    // SAFETY: as in `on_error`.
    let text = unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned();
    tracing::warn!("MuJoCo: {text}");
}

/// Installs the handlers once per process.
pub fn install() {
    INSTALL.call_once(|| {
        type Handler = unsafe extern "C" fn(*const c_char);
        // SAFETY: the globals are written once, before the first guarded call. `on_error` is
        // declared "C-unwind" so that its unwind may leave it; the pointer type of MuJoCo's
        // global differs only in that, with the same calling convention. It unwinds only inside
        // `guarded`, whose MuJoCo calls are declared "C-unwind"; the unwind passes through
        // MuJoCo's C frames (which carry unwind tables on the supported platforms), as the C++
        // exception of MuJoCo's Python bindings does, to the `catch_unwind` there.
        unsafe {
            let error = std::mem::transmute::<extern "C-unwind" fn(*const c_char), Handler>(on_error);
            mujoco_rs::mujoco_c::mju_user_error = Some(error);
            mujoco_rs::mujoco_c::mju_user_warning = Some(on_warning);
        }
    });
}

/// Runs `call` with MuJoCo's errors unwinding, turning one into [`EnvError::Mujoco`].
fn guarded(what: &'static str, call: impl FnOnce()) -> Result<()> {
    install();
    let outer = GUARDED.replace(true);
    let outcome = catch_unwind(AssertUnwindSafe(call));
    GUARDED.set(outer);
    match outcome {
        Ok(()) => Ok(()),
        Err(payload) => match payload.downcast::<MujocoFatal>() {
            Ok(fatal) => Err(EnvError::Mujoco { what, message: fatal.0 }),
            Err(other) => resume_unwind(other),
        },
    }
}

/// `n` calls of `mj_step`, stopped by a MuJoCo error, which is returned. The data's stack is
/// then where the error cut it off: the caller resets it (see `Physics`).
pub fn step(model: &mjModel, data: &mut mjData, n: usize) -> Result<()> {
    guarded("stepping the physics", || {
        for _ in 0..n {
            // SAFETY: `model` and `data` are a compiled model and its data (the references
            // guarantee they are live and the data is not aliased).
            unsafe { mj_step_unwinding(model, data) };
        }
    })
}

/// One `mj_forward`, a MuJoCo error returned.
pub fn forward(model: &mjModel, data: &mut mjData) -> Result<()> {
    // SAFETY: as in `step`.
    guarded("computing the state", || unsafe { mj_forward_unwinding(model, data) })
}
