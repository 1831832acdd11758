//! Offscreen OpenGL through Mesa's OSMesa software rasteriser.
//!
//! libOSMesa is opened at run time with `RTLD_GLOBAL`, because MuJoCo finds
//! `OSMesaGetProcAddress` among the process's global symbols when `MUJOCO_GL=osmesa`.

use std::ffi::c_void;
use std::sync::OnceLock;

use crate::error::{EnvError, Result};

const OSMESA_RGBA: u32 = 0x1908;
const GL_UNSIGNED_BYTE: u32 = 0x1401;

type CreateContextExt = unsafe extern "C" fn(u32, i32, i32, i32, *mut c_void) -> *mut c_void;
type MakeCurrent = unsafe extern "C" fn(*mut c_void, *mut c_void, u32, i32, i32) -> u8;
type DestroyContext = unsafe extern "C" fn(*mut c_void);

struct OsMesaApi {
    _library: libloading::os::unix::Library,
    create_context_ext: CreateContextExt,
    make_current: MakeCurrent,
    destroy_context: DestroyContext,
}

fn unavailable(reason: impl std::fmt::Display) -> EnvError {
    EnvError::GlUnavailable { backend: "osmesa", reason: reason.to_string() }
}

/// Why libOSMesa could not be loaded (kept, and given to every later caller).
#[derive(Debug, Clone, thiserror::Error)]
enum LoadFailure {
    /// The library is not installed or cannot be opened.
    #[error("cannot open libOSMesa.so.8 ({0}); install libosmesa6")]
    Open(String),
    /// The library lacks a function the renderer calls.
    #[error("libOSMesa: {0}")]
    Symbol(String),
}

fn api() -> Result<&'static OsMesaApi> {
    static API: OnceLock<std::result::Result<OsMesaApi, LoadFailure>> = OnceLock::new();
    API.get_or_init(|| {
        use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
        // SAFETY: libOSMesa's initialisers have no preconditions; the handle lives in a static.
        let library = unsafe { Library::open(Some("libOSMesa.so.8"), RTLD_NOW | RTLD_GLOBAL) }
            .or_else(|_| unsafe { Library::open(Some("libOSMesa.so"), RTLD_NOW | RTLD_GLOBAL) })
            .map_err(|e| LoadFailure::Open(e.to_string()))?;
        // SAFETY: the symbols are looked up by their OSMesa names and cast to the C signatures of
        // osmesa.h; the function pointers stay valid while `library` is open.
        unsafe {
            let symbol = |name: &[u8]| {
                library.get::<*mut c_void>(name).map(|s| *s).map_err(|e| LoadFailure::Symbol(e.to_string()))
            };
            let create_context_ext =
                std::mem::transmute::<*mut c_void, CreateContextExt>(symbol(b"OSMesaCreateContextExt\0")?);
            let make_current = std::mem::transmute::<*mut c_void, MakeCurrent>(symbol(b"OSMesaMakeCurrent\0")?);
            let destroy_context =
                std::mem::transmute::<*mut c_void, DestroyContext>(symbol(b"OSMesaDestroyContext\0")?);
            Ok(OsMesaApi { _library: library, create_context_ext, make_current, destroy_context })
        }
    })
    .as_ref()
    .map_err(unavailable)
}

/// An OSMesa context and the colour buffer it is bound to.
#[derive(Debug)]
pub struct OsMesaContext {
    context: *mut c_void,
    buffer: Vec<u8>,
    width: i32,
    height: i32,
}

impl OsMesaContext {
    /// Creates an RGBA context with a 24-bit depth and 8-bit stencil buffer.
    pub fn new(width: usize, height: usize) -> Result<Self> {
        let api = api()?;
        // SAFETY: arguments follow osmesa.h; a null share list creates an independent context.
        let context = unsafe { (api.create_context_ext)(OSMESA_RGBA, 24, 8, 0, std::ptr::null_mut()) };
        if context.is_null() {
            return Err(unavailable("OSMesaCreateContextExt returned no context"));
        }
        let (width, height) = (width.max(1) as i32, height.max(1) as i32);
        Ok(Self { context, buffer: vec![0; width as usize * height as usize * 4], width, height })
    }

    /// Makes the context current on the calling thread.
    pub fn make_current(&self) -> Result<()> {
        let api = api()?;
        // SAFETY: `buffer` holds width * height RGBA bytes and lives as long as the context; OSMesa
        // only writes into it while this context is current.
        let ok = unsafe {
            (api.make_current)(
                self.context,
                self.buffer.as_ptr() as *mut c_void,
                GL_UNSIGNED_BYTE,
                self.width,
                self.height,
            )
        };
        if ok == 0 { Err(unavailable("OSMesaMakeCurrent failed")) } else { Ok(()) }
    }
}

impl Drop for OsMesaContext {
    fn drop(&mut self) {
        if let Ok(api) = api() {
            // SAFETY: `context` came from OSMesaCreateContextExt and is destroyed exactly once.
            unsafe { (api.destroy_context)(self.context) };
        }
    }
}
