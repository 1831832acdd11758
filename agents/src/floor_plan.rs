//! What a top-down plot of an episode shows of its scene: the tables, the obstacles placed in
//! the episode, the object's start and the goal, read from the simulator once at its start.

use m4d_env::{ObjectKind, Physics};

/// What a top-down plot of an episode draws of its scene, in the plane (x0, y0, x1, y1).
#[derive(Debug, Clone, Default)]
pub struct FloorPlan {
    /// Table tops and counters, with their names.
    pub furniture: Vec<([f64; 4], String)>,
    /// The obstacles placed in the episode.
    pub obstacles: Vec<[f64; 4]>,
    /// Where the object started.
    pub object: Option<[f64; 2]>,
    /// The goal region (container, pot, target or handle).
    pub goal: Option<[f64; 4]>,
}

/// Parked bodies wait this far from the stage (m).
const OFF_STAGE: f64 = 15.0;

impl FloorPlan {
    /// The floor plan of the episode `physics` holds (tables from the scene index, the obstacles
    /// placed on stage with the extent of their geoms, the object's position and the task's
    /// goal site).
    pub fn of(physics: &Physics, object: ObjectKind, goal_site: Option<&str>) -> Self {
        let scene = physics.scene();
        let furniture =
            scene.surfaces.iter().map(|s| (s.extent, s.name.trim_end_matches("_surface").replace('_', " "))).collect();
        let on_stage = |body: &&usize| physics.body_position(**body)[..2].iter().all(|v| v.abs() < OFF_STAGE);
        let obstacles =
            scene.obstacles.iter().filter(on_stage).flat_map(|&body| physics.body_footprints(body)).collect();
        let start = physics.body_position(scene.object(object).body);
        let goal = goal_site.and_then(|name| scene.site(name).ok()).map(|site| {
            let ([x, y, _], [hx, hy, _]) = (physics.site_pose(site).pos, physics.model().site_size()[site]);
            let (hx, hy) = (hx.max(0.03), hy.max(0.03));
            [x - hx, y - hy, x + hx, y + hy]
        });
        Self { furniture, obstacles, object: Some([start[0], start[1]]), goal }
    }

    /// Every corner and point it holds, for framing a plot around them.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let corners = |r: &[f64; 4]| [(r[0], r[1]), (r[2], r[3])];
        self.furniture
            .iter()
            .flat_map(move |(r, _)| corners(r))
            .chain(self.obstacles.iter().flat_map(corners))
            .chain(self.goal.iter().flat_map(corners))
            .chain(self.object.iter().map(|p| (p[0], p[1])))
    }
}
