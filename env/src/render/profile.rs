//! Visual profiles: `fast` (the scenes' defaults, tuned for CPU rendering) and `quality`.

use mujoco_rs::prelude::*;

use crate::error::{Result, parse_named};

/// How much visual fidelity to trade for rendering speed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VisualProfile {
    /// No multisampling, no shadows, no reflections, coarse tessellation of round geoms and a
    /// single scene light: about ten times faster on CPU.
    #[default]
    Fast,
    /// 4x multisampling, shadows, a reflective floor, MuJoCo's default tessellation and every
    /// scene light.
    Quality,
}

impl VisualProfile {
    /// Every profile.
    pub const ALL: [VisualProfile; 2] = [VisualProfile::Fast, VisualProfile::Quality];

    /// The profile's name.
    pub fn name(self) -> &'static str {
        match self {
            VisualProfile::Fast => "fast",
            VisualProfile::Quality => "quality",
        }
    }

    /// Parses a profile name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("visual profile", name, &Self::ALL, Self::name)
    }

    /// Sets the model's visual options for this profile; call before creating a renderer.
    pub fn apply(self, model: &mut MjModel) {
        let quality = self == VisualProfile::Quality;
        let settings = &mut model.vis_mut().quality;
        settings.offsamples = if quality { 4 } else { 0 };
        (settings.numslices, settings.numstacks) = if quality { (28, 16) } else { (12, 6) };
        for shadow in model.light_castshadow_mut() {
            *shadow = quality;
        }
        if let Some(fill) = model.name_to_id(MjtObjBase::mjOBJ_LIGHT, "fill") {
            model.light_active_mut()[fill] = quality;
        }
        if let Some(floor) = model.name_to_id(MjtObjBase::mjOBJ_MATERIAL, "floor") {
            model.mat_reflectance_mut()[floor] = if quality { 0.15 } else { 0.0 };
        }
    }
}
