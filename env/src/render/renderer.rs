//! Rendering a set of cameras from one physics state.

use std::sync::{Mutex, MutexGuard};

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;

use crate::error::{EnvError, Result};

use super::culling::cull_and_order;
use super::{GlBackend, GlContext};

/// One camera's picture: `height` rows of `width` RGB pixels, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraImage {
    /// Camera name.
    pub camera: String,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `height * width * 3` bytes.
    pub rgb: Vec<u8>,
    /// Distance from the camera in metres, `height * width` values, when depth was asked for.
    pub depth: Option<Vec<f32>>,
}

/// An offscreen renderer for a fixed list of cameras at one image size.
///
/// It owns its OpenGL context, which it makes current on the calling thread before each use;
/// the context and MuJoCo's GPU resources are freed on drop.
pub struct Renderer {
    // Field order matters: the scene and MuJoCo's context drop while `gl` is still alive (and
    // made current by `Drop`), then `gl` is destroyed.
    scene: MjvScene,
    context: MjrContext,
    option: MjvOption,
    cameras: Vec<(String, MjvCamera)>,
    width: usize,
    height: usize,
    depth: bool,
    znear: f32,
    zfar: f32,
    rgb_scratch: Vec<u8>,
    depth_scratch: Vec<f32>,
    /// Whether geoms out of a camera's view are left out of its draw and the rest drawn nearest
    /// first ([`super::culling`]).
    culling: bool,
    /// The geoms each camera drew in the last render.
    drawn_geoms: Vec<usize>,
    gl: GlContext,
    /// The process's OpenGL lock ([`gl_lock`]), held from the start of `Drop` until every field
    /// above has dropped (fields drop in order).
    teardown: Option<MutexGuard<'static, ()>>,
}

/// Serialises every renderer's use of OpenGL across the process: making, drawing and
/// teardown. All contexts of the process share one Mesa screen (one EGL display), and the
/// software rasteriser of the Mesa release this runs on (llvmpipe) is not safe when two threads
/// draw through it at once: a two-job collection died with SIGSEGV inside llvmpipe under
/// `mjr_render`, the other worker waiting on a lock of the same screen in the same call (from
/// the core dump). MuJoCo also reloads its process-wide table of OpenGL functions with every
/// `mjr_makeContext`. Physics, control and policies run outside the lock.
fn gl_lock() -> MutexGuard<'static, ()> {
    static GL: Mutex<()> = Mutex::new(());
    // the lock guards no data, so a panic while it was held leaves nothing inconsistent
    GL.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("backend", &self.gl.backend())
            .field("cameras", &self.cameras.iter().map(|(n, _)| n).collect::<Vec<_>>())
            .field("width", &self.width)
            .field("height", &self.height)
            .finish()
    }
}

/// The largest offscreen buffer side a model may ask for (px).
pub const MAX_OFFSCREEN: usize = 16384;

impl Renderer {
    /// Creates a renderer for `cameras` (name, id) at `width` x `height`, which must fit the
    /// model's offscreen buffer.
    pub fn new(
        model: &MjModel,
        backend: GlBackend,
        cameras: &[(String, usize)],
        width: usize,
        height: usize,
        depth: bool,
    ) -> Result<Self> {
        let global = &model.vis().global;
        let (max_width, max_height) = (global.offwidth as usize, global.offheight as usize);
        if width == 0 || height == 0 || width > max_width || height > max_height {
            return Err(EnvError::ImageSize { width, height, max_width, max_height });
        }
        // MuJoCo exits the process when the driver refuses its offscreen buffer; no GL driver
        // takes one beyond this side (llvmpipe's and most GPUs' renderbuffer limit)
        if max_width > MAX_OFFSCREEN || max_height > MAX_OFFSCREEN {
            return Err(EnvError::InvalidConfig {
                field: "visual/global offwidth, offheight",
                value: format!("{max_width}x{max_height}"),
                expected: format!("an offscreen buffer of at most {MAX_OFFSCREEN} px a side"),
            });
        }
        let making = gl_lock();
        let gl = GlContext::new(backend, max_width, max_height)?;
        // SAFETY: `GlContext::new` made a context current on this thread; the context outlives
        // the MjrContext (field order) and `Drop` makes it current again before both are freed.
        let mut context = unsafe { MjrContext::new(model) };
        context.offscreen();
        gl.release()?;
        drop(making);
        let map = &model.vis().map;
        let extent = model.stat().extent as f32;
        Ok(Self {
            scene: MjvScene::new(model, model.ffi().ngeom as usize + 100),
            context,
            option: MjvOption::default(),
            cameras: cameras.iter().map(|(name, id)| (name.clone(), MjvCamera::new_fixed(*id))).collect(),
            width,
            height,
            depth,
            znear: map.znear * extent,
            zfar: map.zfar * extent,
            rgb_scratch: vec![0; width * height * 3],
            depth_scratch: if depth { vec![0.0; width * height] } else { Vec::new() },
            culling: true,
            drawn_geoms: vec![0; cameras.len()],
            gl,
            teardown: None,
        })
    }

    /// The backend this renderer draws with.
    pub fn backend(&self) -> GlBackend {
        self.gl.backend()
    }

    /// Image width and height.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Leaves the geoms out of each camera's view out of its draw and draws the rest nearest
    /// first (`true`, the default), or draws every geom of the scene in the scene's order
    /// (`false`): the images are the same bit for bit either way, the first is faster. Scenes
    /// with shadows or reflections are always drawn whole, in order.
    pub fn set_culling(&mut self, culling: bool) {
        self.culling = culling;
    }

    /// How many geoms each camera drew in the last render, in camera order.
    pub fn drawn_geoms(&self) -> &[usize] {
        &self.drawn_geoms
    }

    /// Renders every camera from the current state of `data` (no physics happens in between).
    /// The context is current only while it renders (see [`GlContext::release`]).
    pub fn render<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<Vec<CameraImage>> {
        let _drawing = gl_lock();
        self.gl.make_current()?;
        let images = self.render_cameras(data);
        self.gl.release()?;
        images
    }

    fn render_cameras<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<Vec<CameraImage>> {
        let viewport = MjrRectangle::new(0, 0, self.width as i32, self.height as i32);
        let mut images = Vec::with_capacity(self.cameras.len());
        for ((name, camera), drawn) in self.cameras.iter_mut().zip(&mut self.drawn_geoms) {
            self.scene.update(data, &self.option, &MjvPerturb::default(), camera);
            if self.culling {
                cull_and_order(&mut self.scene, self.width as f32 / self.height as f32);
            }
            *drawn = self.scene.ngeom() as usize;
            self.scene.render(&viewport, &self.context);
            let depth = if self.depth { Some(self.depth_scratch.as_mut_slice()) } else { None };
            self.context
                .read_pixels(Some(&mut self.rgb_scratch), depth, &viewport)
                .map_err(|e| EnvError::GlUnavailable { backend: self.gl.backend().name(), reason: e.to_string() })?;
            let rgb = flip_rows(&self.rgb_scratch, self.width * 3);
            let depth = self.depth.then(|| {
                let (near, far) = (self.znear, self.zfar);
                flip_rows(&self.depth_scratch, self.width)
                    .into_iter()
                    .map(|z| near / (1.0 - z * (1.0 - near / far)))
                    .collect()
            });
            images.push(CameraImage { camera: name.clone(), width: self.width, height: self.height, rgb, depth });
        }
        Ok(images)
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        self.teardown = Some(gl_lock());
        // MuJoCo frees its GPU resources in the current context; the fields drop after this.
        let _ = self.gl.make_current();
    }
}

/// OpenGL reads bottom row first; images are stored top row first.
fn flip_rows<T: Copy>(pixels: &[T], row_len: usize) -> Vec<T> {
    let mut flipped = Vec::with_capacity(pixels.len());
    for row in pixels.chunks_exact(row_len).rev() {
        flipped.extend_from_slice(row);
    }
    flipped
}
