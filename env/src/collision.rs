//! Collision detection: a contact between a robot geom and a scene geom that is not allowed.

use crate::physics::{ContactPair, Physics};

/// Which robot-scene contacts count as collisions.
#[derive(Debug, Clone, Default)]
pub struct CollisionRules {
    /// Geom name prefixes of the robot that may touch `allowed_targets` (e.g. the fingers).
    pub allowed_robot_prefixes: Vec<String>,
    /// Geom name prefixes of scene geoms those robot geoms may touch (e.g. the object).
    pub allowed_targets: Vec<String>,
}

impl CollisionRules {
    /// Default rules of a scene without a task: the fingers and hand may touch the objects; the
    /// wheels may touch the floor; every other robot-scene contact is a collision.
    pub fn scene_default() -> Self {
        Self {
            allowed_robot_prefixes: vec!["finger_".into(), "hand_".into()],
            allowed_targets: vec!["banana".into(), "croissant".into(), "eggplant".into()],
        }
    }

    fn allowed(&self, robot_geom: &str, scene_geom: &str) -> bool {
        if robot_geom.starts_with("wheel_") && scene_geom == "floor" {
            return true;
        }
        self.allowed_robot_prefixes.iter().any(|p| robot_geom.starts_with(p.as_str()))
            && self.allowed_targets.iter().any(|t| scene_geom.starts_with(t.as_str()))
    }

    /// The colliding pairs among the current contacts, robot geom first.
    pub fn collisions(&self, physics: &Physics) -> Vec<ContactPair> {
        let mut pairs = Vec::new();
        for (g1, g2) in physics.contact_geoms() {
            let (robot, scene) = match (physics.is_robot_geom(g1), physics.is_robot_geom(g2)) {
                (true, false) => (g1, g2),
                (false, true) => (g2, g1),
                _ => continue,
            };
            let (robot_name, scene_name) = (physics.geom_name(robot), physics.geom_name(scene));
            let pair = ContactPair { geom1: robot_name, geom2: scene_name };
            if !self.allowed(&pair.geom1, &pair.geom2) && !pairs.contains(&pair) {
                pairs.push(pair);
            }
        }
        pairs
    }
}
