//! A summary of a compiled scene: its cameras, joints and actuators, for `m4d info` and the
//! Python package.

use mujoco_rs::prelude::*;
use serde::Serialize;

use crate::assets::{ModelSource, SceneId};
use crate::error::Result;

/// A joint: name, type and range when limited.
#[derive(Debug, Clone, Serialize)]
pub struct Joint {
    /// Joint name.
    pub name: String,
    /// `free`, `ball`, `slide` or `hinge`.
    pub kind: &'static str,
    /// Limits, when the joint is limited.
    pub range: Option<[f64; 2]>,
}

/// An actuator and its control range.
#[derive(Debug, Clone, Serialize)]
pub struct Actuator {
    /// Actuator name.
    pub name: String,
    /// Control range.
    pub ctrl_range: [f64; 2],
}

/// A camera and its vertical field of view.
#[derive(Debug, Clone, Serialize)]
pub struct Camera {
    /// Camera name.
    pub name: String,
    /// Vertical field of view (degrees).
    pub fovy_deg: f64,
}

/// What a compiled scene contains.
#[derive(Debug, Clone, Serialize)]
pub struct SceneSummary {
    /// Scene name.
    pub name: &'static str,
    /// Scene file under `mjcf/`.
    pub file: &'static str,
    /// Number of bodies.
    pub bodies: usize,
    /// Number of geoms.
    pub geoms: usize,
    /// Cameras.
    pub cameras: Vec<Camera>,
    /// Joints.
    pub joints: Vec<Joint>,
    /// Actuators.
    pub actuators: Vec<Actuator>,
    /// Offscreen buffer size (width, height): the largest image a renderer can make.
    pub offscreen_buffer: [usize; 2],
}

impl SceneSummary {
    /// Compiles the embedded scene and summarises it.
    pub fn of(scene: SceneId) -> Result<Self> {
        let model = ModelSource::Embedded(scene).load()?;
        let name = |obj, id| model.id_to_name(obj, id).unwrap_or("").to_owned();
        let ffi = model.ffi();
        let joints = (0..ffi.njnt as usize)
            .map(|id| {
                let kind = match model.jnt_type()[id] {
                    MjtJoint::mjJNT_FREE => "free",
                    MjtJoint::mjJNT_BALL => "ball",
                    MjtJoint::mjJNT_SLIDE => "slide",
                    MjtJoint::mjJNT_HINGE => "hinge",
                };
                let limited = model.jnt_limited()[id];
                Joint { name: name(MjtObjBase::mjOBJ_JOINT, id), kind, range: limited.then(|| model.jnt_range()[id]) }
            })
            .collect();
        let actuators = (0..ffi.nu as usize)
            .map(|id| Actuator {
                name: name(MjtObjBase::mjOBJ_ACTUATOR, id),
                ctrl_range: model.actuator_ctrlrange()[id],
            })
            .collect();
        let cameras = (0..ffi.ncam as usize)
            .map(|id| Camera { name: name(MjtObjBase::mjOBJ_CAMERA, id), fovy_deg: model.cam_fovy()[id] })
            .collect();
        let global = &model.vis().global;
        Ok(SceneSummary {
            name: scene.name(),
            file: scene.relative_path(),
            bodies: ffi.nbody as usize,
            geoms: ffi.ngeom as usize,
            cameras,
            joints,
            actuators,
            offscreen_buffer: [global.offwidth as usize, global.offheight as usize],
        })
    }
}
