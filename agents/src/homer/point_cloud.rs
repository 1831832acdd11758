//! HoMeR's point-cloud observation: the depth of the front camera and the rear one (which
//! HoMeR keeps fixed) fused into one coloured world-frame cloud around the robot, the floor
//! cropped away, farthest-point-sampled to a fixed number of points. Recording and acting read
//! it through this one function, so the keypose policy sees at run time what it was trained on.

use m4d_env::point_cloud::{Workspace, fused_point_cloud};
use m4d_env::{Observation, Physics};
use m4d_policy::dataset::POINT_LEN;

use crate::error::{AgentError, Result};

/// The cameras whose depth is fused.
pub const CLOUD_CAMERAS: [&str; 2] = ["front", "rear"];

/// Points per cloud (HoMeR's 1024).
pub const CLOUD_POINTS: usize = 1024;

/// Half the side of the square around the base that the cloud covers (m).
const REACH: f64 = 2.5;
/// The lowest point kept (m): the floor is cropped away.
const FLOOR_CROP: f64 = 0.02;
/// The highest point kept (m).
const CEILING_CROP: f64 = 2.0;

/// The box around the robot's base that the cloud covers.
pub fn workspace(physics: &Physics) -> Workspace {
    let [x, y, _] = physics.base_pose();
    Workspace { min: [x - REACH, y - REACH, FLOOR_CROP], max: [x + REACH, y + REACH, CEILING_CROP] }
}

/// The cloud of `n` points (world x, y, z, then r, g, b in [0, 1], flat) seen in `obs`, whose
/// front and rear images carry depth, with the cameras where `physics` has them (the state the
/// observation was made in). Fewer points in the workspace than `n` are repeated in turn.
pub fn observed_cloud(obs: &Observation, physics: &Physics, n: usize) -> Result<Vec<f32>> {
    let images = CLOUD_CAMERAS
        .iter()
        .map(|camera| {
            obs.image(camera).cloned().ok_or_else(|| {
                let cameras: Vec<&str> = obs.images.iter().map(|i| i.camera.as_str()).collect();
                AgentError::Observation(format!(
                    "a point cloud needs the '{camera}' camera image with depth; the observation has [{}]",
                    cameras.join(", ")
                ))
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let points = fused_point_cloud(physics, &images, &workspace(physics), n)?;
    if points.is_empty() {
        return Err(AgentError::Observation(format!(
            "the {} cameras see nothing within {REACH} m of the base above the floor",
            CLOUD_CAMERAS.join(" and ")
        )));
    }
    let mut values = Vec::with_capacity(n * POINT_LEN);
    for point in points.iter().cycle().take(n) {
        values.extend(point.xyz.iter().chain(&point.rgb).map(|&v| v as f32));
    }
    Ok(values)
}
