//! Rendering a set of cameras from one physics state.

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;

use crate::error::{EnvError, Result};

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
    gl: GlContext,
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
            return Err(EnvError::ImageTooLarge { width, height, max_width, max_height });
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
        let gl = GlContext::new(backend, max_width, max_height)?;
        // SAFETY: `GlContext::new` made a context current on this thread; the context outlives
        // the MjrContext (field order) and `Drop` makes it current again before both are freed.
        let mut context = unsafe { MjrContext::new(model) };
        context.offscreen();
        gl.release()?;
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
            gl,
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

    /// Renders every camera from the current state of `data` (no physics happens in between).
    /// The context is current only while it renders (see [`GlContext::release`]).
    pub fn render<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<Vec<CameraImage>> {
        self.gl.make_current()?;
        let images = self.render_cameras(data);
        self.gl.release()?;
        images
    }

    fn render_cameras<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<Vec<CameraImage>> {
        let viewport = MjrRectangle::new(0, 0, self.width as i32, self.height as i32);
        let mut images = Vec::with_capacity(self.cameras.len());
        for (name, camera) in &mut self.cameras {
            self.scene.update(data, &self.option, &MjvPerturb::default(), camera);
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
        // MuJoCo frees its GPU resources in the current context; the fields drop after this.
        let _ = self.gl.make_current();
    }
}

/// OpenGL reads bottom row first; images are stored top row first.
fn flip_rows<T: Copy>(pixels: &[T], row_len: usize) -> Vec<T> {
    pixels.chunks_exact(row_len).rev().flatten().copied().collect()
}
