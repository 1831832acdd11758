//! Offscreen OpenGL through EGL, without a window system: the device platform first (each GPU,
//! or Mesa's software device), then Mesa's surfaceless platform.
//!
//! libEGL is opened at run time, with `RTLD_GLOBAL`, because MuJoCo finds `eglGetProcAddress`
//! among the process's global symbols when it loads OpenGL.

use std::ffi::c_void;
use std::sync::OnceLock;

use khronos_egl as egl;

use crate::error::{EnvError, Result};

type EglInstance = egl::Instance<egl::Dynamic<libloading::Library, egl::EGL1_5>>;

/// `EGL_PLATFORM_DEVICE_EXT`.
const PLATFORM_DEVICE: egl::Enum = 0x313F;
/// `EGL_PLATFORM_SURFACELESS_MESA`.
const PLATFORM_SURFACELESS: egl::Enum = 0x31DD;

type QueryDevices = unsafe extern "system" fn(i32, *mut *mut c_void, *mut i32) -> egl::Boolean;

/// An EGL call that failed while making a context on one display.
#[derive(Debug, thiserror::Error)]
enum EglCallError {
    /// The call returned an error.
    #[error("{name}: {error}")]
    Call {
        /// The EGL function.
        name: &'static str,
        /// What EGL reported.
        error: egl::Error,
    },
    /// The display offers no configuration the renderer can use.
    #[error("no RGBA8 + depth24 configuration")]
    NoConfig,
}

fn unavailable(reason: impl std::fmt::Display) -> EnvError {
    EnvError::GlUnavailable { backend: "egl", reason: reason.to_string() }
}

/// Why the EGL library could not be loaded (kept, and given to every later caller).
#[derive(Debug, Clone, thiserror::Error)]
enum LoadFailure {
    /// The library is not installed or cannot be opened.
    #[error("cannot open libEGL.so.1 ({0}); install libegl1 and libegl-mesa0")]
    Open(String),
    /// The library is older than EGL 1.5.
    #[error("libEGL.so.1 lacks EGL 1.5: {0}")]
    Version(String),
}

/// The process-wide EGL library, loaded once.
fn instance() -> Result<&'static EglInstance> {
    static INSTANCE: OnceLock<std::result::Result<EglInstance, LoadFailure>> = OnceLock::new();
    INSTANCE
        .get_or_init(|| {
            use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
            // SAFETY: libEGL's initialisers have no preconditions; the handle stays open for the
            // life of the process because the instance lives in a static.
            let library = unsafe { Library::open(Some("libEGL.so.1"), RTLD_NOW | RTLD_GLOBAL) }
                .map_err(|e| LoadFailure::Open(e.to_string()))?;
            // SAFETY: the library is the system's libEGL, which implements the EGL 1.5 API.
            unsafe { EglInstance::load_required_from(library.into()) }.map_err(|e| LoadFailure::Version(e.to_string()))
        })
        .as_ref()
        .map_err(unavailable)
}

/// An EGL context bound to a display; it renders with no surface of its own.
#[derive(Debug)]
pub struct EglContext {
    display: egl::Display,
    context: egl::Context,
}

impl EglContext {
    /// Opens a context on the device `MUJOCO_EGL_DEVICE_ID` names, else on the first device
    /// that yields one, else on the surfaceless platform.
    pub fn new() -> Result<Self> {
        let egl = instance()?;
        let mut errors = Vec::new();
        for display in candidate_displays(egl, &mut errors)? {
            match Self::on_display(egl, display) {
                Ok(context) => return Ok(context),
                Err(e) => errors.push(e.to_string()),
            }
        }
        Err(unavailable(if errors.is_empty() { "no EGL display".to_owned() } else { errors.join("; ") }))
    }

    /// A context on `display`; the error names the EGL call that failed.
    fn on_display(egl: &EglInstance, display: egl::Display) -> std::result::Result<Self, EglCallError> {
        let call = |name: &'static str| move |error: egl::Error| EglCallError::Call { name, error };
        egl.initialize(display).map_err(call("eglInitialize"))?;
        let attributes = [
            egl::SURFACE_TYPE,
            egl::PBUFFER_BIT,
            egl::RENDERABLE_TYPE,
            egl::OPENGL_BIT,
            egl::RED_SIZE,
            8,
            egl::GREEN_SIZE,
            8,
            egl::BLUE_SIZE,
            8,
            egl::ALPHA_SIZE,
            8,
            egl::DEPTH_SIZE,
            24,
            egl::STENCIL_SIZE,
            8,
            egl::NONE,
        ];
        let config = egl
            .choose_first_config(display, &attributes)
            .map_err(call("eglChooseConfig"))?
            .ok_or(EglCallError::NoConfig)?;
        egl.bind_api(egl::OPENGL_API).map_err(call("eglBindAPI(OpenGL)"))?;
        let context = egl.create_context(display, config, None, &[egl::NONE]).map_err(call("eglCreateContext"))?;
        Ok(Self { display, context })
    }

    /// Makes the context current on the calling thread.
    pub fn make_current(&self) -> Result<()> {
        instance()?
            .make_current(self.display, None, None, Some(self.context))
            .map_err(|e| unavailable(format!("eglMakeCurrent: {e}")))
    }

    /// Leaves the calling thread without a current EGL context.
    pub fn release(&self) -> Result<()> {
        instance()?
            .make_current(self.display, None, None, None)
            .map_err(|e| unavailable(format!("eglMakeCurrent(none): {e}")))
    }
}

impl Drop for EglContext {
    fn drop(&mut self) {
        if let Ok(egl) = instance() {
            // The display is shared by every context of the process, so it is not terminated.
            let _ = egl.make_current(self.display, None, None, None);
            let _ = egl.destroy_context(self.display, self.context);
        }
    }
}

/// The device `MUJOCO_EGL_DEVICE_ID` chooses among `count`, if set; as MuJoCo's Python bindings
/// do, anything but an index below the number of devices is an error.
fn chosen_device(count: usize) -> Result<Option<usize>> {
    let Ok(value) = std::env::var("MUJOCO_EGL_DEVICE_ID") else { return Ok(None) };
    match value.trim().parse::<usize>() {
        Ok(index) if index < count => Ok(Some(index)),
        _ => Err(unavailable(format!(
            "MUJOCO_EGL_DEVICE_ID = {value:?}: expected an integer from 0 to {} (this machine has {count} EGL devices)",
            count as isize - 1
        ))),
    }
}

/// Displays to try, in order: the chosen device, or every EGL device then the surfaceless
/// platform.
fn candidate_displays(egl: &EglInstance, errors: &mut Vec<String>) -> Result<Vec<egl::Display>> {
    let mut displays = Vec::new();
    let devices = query_devices(egl);
    let chosen = chosen_device(devices.len())?;
    for (index, device) in devices.iter().enumerate() {
        if chosen.is_some_and(|c| c != index) {
            continue;
        }
        // SAFETY: `device` is an EGLDeviceEXT returned by eglQueryDevicesEXT, which is what the
        // device platform takes as its native display.
        match unsafe { egl.get_platform_display(PLATFORM_DEVICE, *device, &[egl::ATTRIB_NONE]) } {
            Ok(display) => displays.push(display),
            Err(e) => errors.push(format!("device {index}: {e}")),
        }
    }
    if chosen.is_some() {
        return Ok(displays);
    }
    // SAFETY: the surfaceless platform takes EGL_DEFAULT_DISPLAY (null) as its native display.
    match unsafe { egl.get_platform_display(PLATFORM_SURFACELESS, std::ptr::null_mut(), &[egl::ATTRIB_NONE]) } {
        Ok(display) => displays.push(display),
        Err(e) => errors.push(format!("surfaceless platform: {e}")),
    }
    Ok(displays)
}

fn query_devices(egl: &EglInstance) -> Vec<*mut c_void> {
    let Some(function) = egl.get_proc_address("eglQueryDevicesEXT") else {
        return Vec::new();
    };
    // SAFETY: eglGetProcAddress returned the entry point of eglQueryDevicesEXT, whose C signature
    // is EGLBoolean (EGLint max_devices, EGLDeviceEXT *devices, EGLint *num_devices).
    let query: QueryDevices = unsafe { std::mem::transmute::<extern "system" fn(), QueryDevices>(function) };
    let mut devices = vec![std::ptr::null_mut(); 16];
    let mut count = 0;
    // SAFETY: `devices` holds 16 writable slots and `count` is a valid out pointer.
    let ok = unsafe { query(devices.len() as i32, devices.as_mut_ptr(), &mut count) };
    if ok == egl::FALSE {
        return Vec::new();
    }
    devices.truncate(count.max(0) as usize);
    devices
}
