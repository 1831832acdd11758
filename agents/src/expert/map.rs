//! A 2-D map of the furniture and obstacles around the base, read from the simulator
//! (privileged state): every collidable scene geom that reaches into the base's height band,
//! as an oriented rectangle or a circle, and the clearance of grid cells to the nearest one.

use mujoco_rs::prelude::MjtGeomBase as MjtGeom;

use m4d_env::physics::Physics;

/// Geoms whose lowest point is above this height do not block the base or the carried arm (m).
const BLOCKING_HEIGHT: f64 = 1.7;
/// Grid cell size (m).
pub const RESOLUTION: f64 = 0.05;
/// Free space kept around the furniture's bounding box (m).
const BORDER: f64 = 1.5;

/// The footprint of one scene geom on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A rectangle: centre, unit x axis, half extents along its x and y axes.
    Rectangle {
        /// Centre (x, y in m).
        centre: [f64; 2],
        /// Unit x axis.
        axis: [f64; 2],
        /// Half extents along its x and y axes (m).
        half: [f64; 2],
    },
    /// A circle: centre and radius.
    Circle {
        /// Centre (x, y in m).
        centre: [f64; 2],
        /// Radius (m).
        radius: f64,
    },
}

impl Footprint {
    /// Distance from `p` to the footprint (0 inside).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        match *self {
            Footprint::Rectangle { centre, axis, half } => {
                let d = [p[0] - centre[0], p[1] - centre[1]];
                let local = [d[0] * axis[0] + d[1] * axis[1], -d[0] * axis[1] + d[1] * axis[0]];
                let out = [(local[0].abs() - half[0]).max(0.0), (local[1].abs() - half[1]).max(0.0)];
                out[0].hypot(out[1])
            }
            Footprint::Circle { centre, radius } => ((p[0] - centre[0]).hypot(p[1] - centre[1]) - radius).max(0.0),
        }
    }

    /// Axis-aligned bounds (min x, min y, max x, max y).
    fn bounds(&self) -> [f64; 4] {
        match *self {
            Footprint::Rectangle { centre, axis, half } => {
                let ex = (axis[0] * half[0]).abs() + (axis[1] * half[1]).abs();
                let ey = (axis[1] * half[0]).abs() + (axis[0] * half[1]).abs();
                [centre[0] - ex, centre[1] - ey, centre[0] + ex, centre[1] + ey]
            }
            Footprint::Circle { centre, radius } => {
                [centre[0] - radius, centre[1] - radius, centre[0] + radius, centre[1] + radius]
            }
        }
    }
}

/// Footprints of the scene geoms that can block the base: collidable, not the robot's, not
/// the floor, not a free object, reaching below [`BLOCKING_HEIGHT`], and not parked off stage.
pub fn footprints(physics: &Physics) -> Vec<Footprint> {
    let model = physics.model();
    let data = physics.data();
    let mut out = Vec::new();
    for g in 0..model.ffi().ngeom as usize {
        let collidable = model.geom_contype()[g] != 0 || model.geom_conaffinity()[g] != 0;
        let body = model.geom_bodyid()[g] as usize;
        let free_object = model.body_jntnum()[body] > 0 && model.body_rootid()[body] as usize == body && body != 0;
        let parked = model.geom_group()[g] == m4d_env::physics::HIDDEN_GEOM_GROUP;
        if !collidable || physics.is_robot_geom(g) || free_object || parked {
            continue;
        }
        let pos = data.geom_xpos()[g];
        let m = data.geom_xmat()[g];
        let size = model.geom_size()[g];
        // vertical half extent of the geom's bounding box
        let half_z = match model.geom_type()[g] {
            MjtGeom::mjGEOM_PLANE => continue,
            MjtGeom::mjGEOM_BOX => (m[6] * size[0]).abs() + (m[7] * size[1]).abs() + (m[8] * size[2]).abs(),
            MjtGeom::mjGEOM_SPHERE => size[0],
            // cylinders and capsules: axis is the geom's z
            _ => m[8].abs() * size[1] + size[0],
        };
        if pos[2] - half_z > BLOCKING_HEIGHT || pos[2] + half_z < 0.0 {
            continue;
        }
        let centre = [pos[0], pos[1]];
        let footprint = match model.geom_type()[g] {
            MjtGeom::mjGEOM_BOX => {
                // the box's horizontal extent: its x axis projected on the floor (furniture stands upright)
                let norm = m[0].hypot(m[3]).max(1e-9);
                Footprint::Rectangle { centre, axis: [m[0] / norm, m[3] / norm], half: [size[0], size[1]] }
            }
            MjtGeom::mjGEOM_SPHERE => Footprint::Circle { centre, radius: size[0] },
            _ if m[8].abs() > 0.99 => Footprint::Circle { centre, radius: size[0] },
            _ => {
                // a lying cylinder or capsule: the rectangle around its axis
                let axis = [m[2], m[5]];
                let norm = axis[0].hypot(axis[1]).max(1e-9);
                Footprint::Rectangle {
                    centre,
                    axis: [axis[0] / norm, axis[1] / norm],
                    half: [size[1] * norm + size[0], size[0]],
                }
            }
        };
        out.push(footprint);
    }
    out
}

/// Clearance of each grid cell centre to the nearest footprint.
#[derive(Debug, Clone)]
pub struct ClearanceMap {
    origin: [f64; 2],
    width: usize,
    height: usize,
    clearance: Vec<f64>,
    footprints: Vec<Footprint>,
}

impl ClearanceMap {
    /// The map of the current scene state, covering the furniture and `extra` points (the
    /// robot's start) with a border.
    pub fn new(physics: &Physics, extra: &[[f64; 2]]) -> Self {
        Self::from_footprints(footprints(physics), extra)
    }

    /// The map of given footprints.
    pub fn from_footprints(footprints: Vec<Footprint>, extra: &[[f64; 2]]) -> Self {
        let mut bounds = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        let points = extra.iter().map(|p| [p[0], p[1], p[0], p[1]]);
        for b in footprints.iter().map(Footprint::bounds).chain(points) {
            bounds = [bounds[0].min(b[0]), bounds[1].min(b[1]), bounds[2].max(b[2]), bounds[3].max(b[3])];
        }
        if !bounds[0].is_finite() {
            bounds = [-1.0, -1.0, 1.0, 1.0];
        }
        let origin = [bounds[0] - BORDER, bounds[1] - BORDER];
        let width = ((bounds[2] + BORDER - origin[0]) / RESOLUTION).ceil() as usize + 1;
        let height = ((bounds[3] + BORDER - origin[1]) / RESOLUTION).ceil() as usize + 1;
        let mut map = Self { origin, width, height, clearance: Vec::with_capacity(width * height), footprints };
        for row in 0..height {
            for col in 0..width {
                let p = map.centre(col, row);
                map.clearance.push(map.clearance_at(p));
            }
        }
        map
    }

    /// Grid size (columns, rows).
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Centre of a cell.
    pub fn centre(&self, col: usize, row: usize) -> [f64; 2] {
        [self.origin[0] + col as f64 * RESOLUTION, self.origin[1] + row as f64 * RESOLUTION]
    }

    /// The cell holding `p`, clamped to the grid.
    pub fn cell(&self, p: [f64; 2]) -> (usize, usize) {
        let col = ((p[0] - self.origin[0]) / RESOLUTION).round().clamp(0.0, (self.width - 1) as f64);
        let row = ((p[1] - self.origin[1]) / RESOLUTION).round().clamp(0.0, (self.height - 1) as f64);
        (col as usize, row as usize)
    }

    /// Clearance of a cell, from the grid.
    pub fn cell_clearance(&self, col: usize, row: usize) -> f64 {
        self.clearance[row * self.width + col]
    }

    /// Exact clearance of a point: its distance to the nearest footprint.
    pub fn clearance_at(&self, p: [f64; 2]) -> f64 {
        self.footprints.iter().map(|f| f.distance(p)).fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_and_circle_distances() {
        let r = Footprint::Rectangle { centre: [1.0, 0.0], axis: [0.0, 1.0], half: [0.5, 0.2] };
        // rotated by 90 degrees: extends 0.2 along world x and 0.5 along world y
        assert!((r.distance([1.5, 0.0]) - 0.3).abs() < 1e-12);
        assert!((r.distance([1.0, 1.0]) - 0.5).abs() < 1e-12);
        assert_eq!(r.distance([1.1, 0.4]), 0.0);
        let c = Footprint::Circle { centre: [0.0, 0.0], radius: 0.5 };
        assert!((c.distance([0.0, 2.0]) - 1.5).abs() < 1e-12);
        let map = ClearanceMap::from_footprints(vec![r, c], &[]);
        let (col, row) = map.cell([1.0, 2.0]);
        assert!((map.cell_clearance(col, row) - map.clearance_at(map.centre(col, row))).abs() < 1e-12);
    }
}
