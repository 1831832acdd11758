//! Distances from the robot's base, its sensor mounts, the shoulder and the elbow to the scene's
//! furniture and obstacles, turned into the collision dampers of the whole-body controller.

use m4d_controllers::constraints::CollisionPoint;
use m4d_controllers::kinematics::DOF;
use mujoco_rs::prelude::MjtObjBase;
use nalgebra::{SMatrix, Vector3};

use crate::physics::Physics;

/// Robot geoms whose distance to obstacles is constrained, each with the allowance (m) by which
/// it may come closer than the dampers' stop distance: the base chassis; the front camera's
/// mount and the two lidars, which stand 3 cm proud of the chassis and would otherwise touch an
/// obstacle that the chassis' damper holds just clear of it (the lidars, on the chassis' corners,
/// are allowed their 3 cm: held to the chassis' stop distance they widen the room the base needs
/// in a gap, and the expert stalls in 5 of 50 `reach-easy` layouts); the arm's shoulder, which
/// sits at table height and would otherwise hit a table's edge when the base closes in on it;
/// and the elbow, which swings out over the base's side when the arm reaches across it.
const ROBOT_GEOMS: [(&str, f64); 6] = [
    ("chassis", 0.0),
    ("front_cam_body", 0.0),
    ("lidar_front_body", 0.03),
    ("lidar_rear_body", 0.03),
    ("link1_c", 0.0),
    ("link4_hub", 0.0),
];
/// Scene geoms that count as obstacles for the base, by name prefix.
const OBSTACLE_PREFIXES: [&str; 8] =
    ["table", "obstacle_", "counter", "microwave_", "stove", "back_wall", "container_", "pot_"];

/// The geom pairs to watch.
#[derive(Debug, Clone, Default)]
pub struct ProximityWatch {
    /// The watched robot geoms and their allowances.
    robot: Vec<(usize, f64)>,
    obstacles: Vec<usize>,
}

impl ProximityWatch {
    /// Finds the watched robot geoms and every obstacle geom of the scene.
    pub fn new(physics: &Physics) -> Self {
        let model = physics.model();
        let robot = ROBOT_GEOMS
            .iter()
            .filter_map(|&(name, allowance)| Some((model.name_to_id(MjtObjBase::mjOBJ_GEOM, name)?, allowance)))
            .collect();
        let obstacles = (0..model.ffi().ngeom as usize)
            .filter(|&g| !physics.is_robot_geom(g))
            .filter(|&g| {
                let contacts = model.geom_contype()[g] != 0 || model.geom_conaffinity()[g] != 0;
                contacts
                    && model
                        .id_to_name(MjtObjBase::mjOBJ_GEOM, g)
                        .is_some_and(|n| OBSTACLE_PREFIXES.iter().any(|p| n.starts_with(p)))
            })
            .collect();
        Self { robot, obstacles }
    }

    /// The robot-obstacle pairs closer than `influence`, with the robot point's Jacobian over
    /// the whole-body coordinates; a geom's distance is reported with its allowance added.
    pub fn points(&self, physics: &mut Physics, influence: f64) -> Vec<CollisionPoint> {
        let base_body = physics.robot().base_body;
        let dofs = physics.robot().whole_body_dofs();
        let nv = physics.model().ffi().nv as usize;
        let mut points = Vec::new();
        for &(robot_geom, allowance) in &self.robot {
            let body = physics.model().geom_bodyid()[robot_geom] as usize;
            for &obstacle in &self.obstacles {
                let mut fromto = [0.0; 6];
                let distance = physics.data_mut().geom_distance(robot_geom, obstacle, influence, Some(&mut fromto));
                if distance + allowance >= influence {
                    continue;
                }
                let on_robot = Vector3::new(fromto[0], fromto[1], fromto[2]);
                let on_obstacle = Vector3::new(fromto[3], fromto[4], fromto[5]);
                let gap = on_robot - on_obstacle;
                // penetrating pairs report the segment the other way round
                let normal = if gap.norm() > 1e-9 { gap.normalize() * distance.signum() } else { continue };
                let (jacp, _) =
                    physics.data().jac(true, false, &[on_robot.x, on_robot.y, on_robot.z], body.max(base_body));
                let jacobian = SMatrix::<f64, 3, DOF>::from_fn(|row, k| jacp[row * nv + dofs[k]]);
                points.push(CollisionPoint { normal, distance: distance + allowance, jacobian });
            }
        }
        points
    }
}
