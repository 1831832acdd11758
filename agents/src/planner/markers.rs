//! Simulated fiducial markers: a marker on a target is detected only while it lies inside the
//! wrist or the front camera's field of view, within range and not hidden behind something,
//! and its pose is then read with noise.

use mujoco_rs::prelude::{MjData, MjtObjBase};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use m4d_env::physics::Physics;

/// The cameras that can read markers.
pub const MARKER_CAMERAS: [&str; 2] = ["wrist", "front"];
/// Markers farther than this are not read (m).
const RANGE: f64 = 3.5;
/// Position noise: a constant part and a part growing with distance (m, m per m).
const POSITION_NOISE: [f64; 2] = [0.004, 0.006];
/// Heading noise (rad).
const YAW_NOISE: f64 = 0.05;

/// A marker to look for: on a body, or on a site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Marker {
    /// On a body, `lift` metres above its origin (on a container's wall), with its heading;
    /// readings give the body's origin.
    Body {
        /// The body's index.
        body: usize,
        /// Height above its origin (m).
        lift: f64,
    },
    /// At a site, with its body's heading.
    Site(usize),
}

/// Running estimate of one marker's pose from its detections.
#[derive(Debug, Clone, Default)]
pub struct Estimate {
    sum: Vector3<f64>,
    yaw_sum: [f64; 2],
    count: usize,
}

impl Estimate {
    /// Detections so far.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The mean detected pose (position and heading about z), if detected at all.
    pub fn pose(&self) -> Option<Isometry3<f64>> {
        (self.count > 0).then(|| {
            let p = self.sum / self.count as f64;
            let yaw = self.yaw_sum[1].atan2(self.yaw_sum[0]);
            Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw))
        })
    }

    fn add(&mut self, position: Vector3<f64>, yaw: f64) {
        self.sum += position;
        self.yaw_sum[0] += yaw.cos();
        self.yaw_sum[1] += yaw.sin();
        self.count += 1;
    }
}

/// Where a marker is seen, the point its readings give, its heading and its body.
fn marker_pose(physics: &Physics, marker: Marker) -> (Vector3<f64>, Vector3<f64>, f64, usize) {
    let data = physics.data();
    let (seen, reported, body) = match marker {
        Marker::Body { body, lift } => {
            let origin = Vector3::from(data.xpos()[body]);
            (origin + Vector3::z() * lift, origin, body)
        }
        Marker::Site(s) => {
            let p = Vector3::from(data.site_xpos()[s]);
            (p, p, physics.model().site_bodyid()[s] as usize)
        }
    };
    let m = data.xmat()[body];
    (seen, reported, m[3].atan2(m[0]), body)
}

/// Looks for `marker` in the marker cameras; on a detection adds a noisy reading to
/// `estimate` and returns true.
pub fn observe(physics: &Physics, marker: Marker, estimate: &mut Estimate, rng: &mut ChaCha8Rng) -> bool {
    let (position, reported, yaw, body) = marker_pose(physics, marker);
    let model = physics.model();
    let mut scratch: Option<MjData<_>> = None;
    for camera in MARKER_CAMERAS {
        let Some(id) = model.name_to_id(MjtObjBase::mjOBJ_CAMERA, camera) else { continue };
        let origin = Vector3::from(physics.data().cam_xpos()[id]);
        let m = physics.data().cam_xmat()[id];
        // camera frame: x right, y up, looking along -z
        let rotation = nalgebra::Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
        let local = rotation.transpose() * (position - origin);
        let distance = local.norm();
        if local.z >= 0.0 || distance > RANGE {
            continue;
        }
        let half_v = (model.cam_fovy()[id].to_radians() / 2.0).tan();
        // the images are square: the horizontal field of view equals the vertical one
        if (local.x / -local.z).abs() > half_v || (local.y / -local.z).abs() > half_v {
            continue;
        }
        // line of sight: the first thing hit must be the marker's body or lie beyond it
        let data = scratch.get_or_insert_with(|| {
            let mut d = MjData::new(model);
            d.qpos_mut().copy_from_slice(physics.data().qpos());
            d.mocap_pos_mut().copy_from_slice(physics.data().mocap_pos());
            d.mocap_quat_mut().copy_from_slice(physics.data().mocap_quat());
            d.kinematics();
            d
        });
        let direction = (position - origin) / distance;
        let start = origin + direction * 0.03;
        let (hit, at) = data.ray(&start.into(), &direction.into(), None, true, None, None);
        let visible = match hit {
            None => true,
            Some(g) => model.geom_bodyid()[g] as usize == body || at + 0.03 >= distance - 0.03,
        };
        if !visible {
            continue;
        }
        let sigma = POSITION_NOISE[0] + POSITION_NOISE[1] * distance;
        let normal = Normal::new(0.0, sigma).expect("positive sigma");
        let noise = Vector3::new(normal.sample(rng), normal.sample(rng), normal.sample(rng));
        let yaw_noise = Normal::new(0.0, YAW_NOISE).expect("positive sigma").sample(rng);
        estimate.add(reported + noise, yaw + yaw_noise);
        return true;
    }
    false
}

/// The marker on a body named `name`, `lift` metres above its origin.
pub fn body_marker(physics: &Physics, name: &str, lift: f64) -> crate::error::Result<Marker> {
    Ok(Marker::Body { body: physics.id_of("body", MjtObjBase::mjOBJ_BODY, name)?, lift })
}

/// The marker at a site named `name`.
pub fn site_marker(physics: &Physics, name: &str) -> crate::error::Result<Marker> {
    Ok(Marker::Site(physics.id_of("site", MjtObjBase::mjOBJ_SITE, name)?))
}
