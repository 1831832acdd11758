//! Choice of the OpenGL backend and the context it yields.

use std::sync::OnceLock;

use crate::error::{EnvError, Result};

use super::{egl::EglContext, osmesa::OsMesaContext};

/// An offscreen OpenGL backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GlBackend {
    /// EGL on a GPU or Mesa's software device (llvmpipe); the default.
    Egl,
    /// Mesa's OSMesa software rasteriser.
    Osmesa,
}

/// The backend this process renders with. MuJoCo resolves OpenGL functions once per process,
/// through the loader `MUJOCO_GL` names, so a process cannot switch backends once it rendered.
static PROCESS_BACKEND: OnceLock<GlBackend> = OnceLock::new();

impl GlBackend {
    /// The name `MUJOCO_GL` uses for this backend.
    pub fn name(self) -> &'static str {
        match self {
            GlBackend::Egl => "egl",
            GlBackend::Osmesa => "osmesa",
        }
    }

    /// Parses a backend name as `MUJOCO_GL` spells it.
    pub fn parse(value: &str) -> Result<Self> {
        match value.to_ascii_lowercase().as_str() {
            "egl" => Ok(GlBackend::Egl),
            "osmesa" => Ok(GlBackend::Osmesa),
            _ => Err(EnvError::UnknownGlBackend { value: value.to_owned() }),
        }
    }

    /// The backend `MUJOCO_GL` selects: EGL when unset or empty.
    pub fn from_env() -> Result<Self> {
        match std::env::var("MUJOCO_GL") {
            Ok(value) if !value.is_empty() => Self::parse(&value),
            _ => Ok(GlBackend::Egl),
        }
    }

    /// Claims this backend for the process; a later claim of the other one is refused.
    fn claim(self) -> Result<()> {
        let held = *PROCESS_BACKEND.get_or_init(|| self);
        if held == self {
            Ok(())
        } else {
            Err(EnvError::GlUnavailable {
                backend: self.name(),
                reason: format!(
                    "this process already renders with {}; MuJoCo binds one OpenGL loader per process",
                    held.name()
                ),
            })
        }
    }
}

/// A current-able offscreen OpenGL context of either backend.
#[derive(Debug)]
pub enum GlContext {
    /// An EGL context without a surface (MuJoCo renders into its own framebuffer object).
    Egl(EglContext),
    /// An OSMesa context with its small backing buffer.
    Osmesa(OsMesaContext),
}

impl GlContext {
    /// Creates a context of `backend`, able to hold a `width` x `height` framebuffer, and makes
    /// it current on the calling thread.
    pub fn new(backend: GlBackend, width: usize, height: usize) -> Result<Self> {
        // MuJoCo resolves OpenGL through the loader that MUJOCO_GL names; a context of another
        // backend would leave it without functions (and MuJoCo ends the process then)
        if let Ok(value) = std::env::var("MUJOCO_GL")
            && !value.is_empty()
            && GlBackend::parse(&value)? != backend
        {
            return Err(EnvError::GlUnavailable {
                backend: backend.name(),
                reason: format!(
                    "MUJOCO_GL={value} makes MuJoCo load OpenGL through {value}; unset it or ask for {value}"
                ),
            });
        }
        backend.claim()?;
        let context = match backend {
            GlBackend::Egl => GlContext::Egl(EglContext::new()?),
            GlBackend::Osmesa => GlContext::Osmesa(OsMesaContext::new(width, height)?),
        };
        context.make_current()?;
        Ok(context)
    }

    /// The backend of this context.
    pub fn backend(&self) -> GlBackend {
        match self {
            GlContext::Egl(_) => GlBackend::Egl,
            GlContext::Osmesa(_) => GlBackend::Osmesa,
        }
    }

    /// Makes the context current on the calling thread.
    pub fn make_current(&self) -> Result<()> {
        match self {
            GlContext::Egl(context) => context.make_current(),
            GlContext::Osmesa(context) => context.make_current(),
        }
    }

    /// Leaves the calling thread without this context current, where that matters: libglvnd
    /// refuses to make another API's context current (a viewer window's GLX context) while an
    /// EGL one is. OSMesa is not dispatched by libglvnd and stays current.
    pub fn release(&self) -> Result<()> {
        match self {
            GlContext::Egl(context) => context.release(),
            GlContext::Osmesa(_) => Ok(()),
        }
    }
}
