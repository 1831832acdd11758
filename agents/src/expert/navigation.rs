//! Base paths on the clearance map: A* over the grid (8-connected, with a cost that keeps the
//! base away from furniture), then shortcut into a few straight segments.

use pathfinding::prelude::astar;

use super::map::{ClearanceMap, RESOLUTION};

/// How much room the base needs: the hard minimum clearance of its centre, and the clearance
/// it prefers (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseFootprint {
    /// Cells with less clearance are never entered (except near the start and the goal).
    pub hard: f64,
    /// Cells with less clearance cost extra, the more the closer.
    pub preferred: f64,
}

impl Default for BaseFootprint {
    /// The DARKO chassis (0.76 x 0.67 m) turns within a 0.51 m circle: 0.42 m is the least a
    /// base crossing a gap side-on needs, 0.62 m leaves room for the carried arm.
    fn default() -> Self {
        Self { hard: 0.42, preferred: 0.62 }
    }
}

/// Radius around a start or goal that has less than the hard clearance inside which the hard
/// clearance does not apply: the base may start or end near a table (m).
const ENDPOINT_ZONE: f64 = 0.5;

/// The cost of entering a cell, per metre travelled (scaled to integers for A*).
fn cell_cost(clearance: f64, footprint: &BaseFootprint) -> u64 {
    let tight = (footprint.preferred - clearance).max(0.0) / footprint.preferred;
    (1000.0 * (1.0 + 30.0 * tight * tight)) as u64
}

/// A path for the base centre from `start` to `goal` through cells with at least the hard
/// clearance, as a polyline whose first point is `start` and last `goal`; None if none exists.
pub fn plan_path(
    map: &ClearanceMap,
    start: [f64; 2],
    goal: [f64; 2],
    footprint: &BaseFootprint,
) -> Option<Vec<[f64; 2]>> {
    let (width, height) = map.size();
    let start_cell = map.cell(start);
    let goal_cell = map.cell(goal);
    // an end that is itself tight (the base starts or stops close to furniture) may be left or
    // reached through tight cells near it
    let tight = |p: [f64; 2]| map.clearance_at(p) < footprint.hard;
    let (tight_start, tight_goal) = (tight(start), tight(goal));
    let near = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < ENDPOINT_ZONE;
    let passable = |col: usize, row: usize| {
        let p = map.centre(col, row);
        (col, row) == start_cell
            || (col, row) == goal_cell
            || map.cell_clearance(col, row) >= footprint.hard
            || (tight_start && near(p, start))
            || (tight_goal && near(p, goal))
    };
    let heuristic = |&(c, r): &(usize, usize)| {
        let dx = c.abs_diff(goal_cell.0) as f64;
        let dy = r.abs_diff(goal_cell.1) as f64;
        (1000.0 * dx.hypot(dy)) as u64
    };
    let successors = |&(c, r): &(usize, usize)| {
        let mut next = Vec::with_capacity(8);
        for (dc, dr) in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)] {
            let (nc, nr) = (c as isize + dc, r as isize + dr);
            if nc < 0 || nr < 0 || nc >= width as isize || nr >= height as isize {
                continue;
            }
            let (nc, nr) = (nc as usize, nr as usize);
            if !passable(nc, nr) {
                continue;
            }
            let length = if dc != 0 && dr != 0 { std::f64::consts::SQRT_2 } else { 1.0 };
            let cost = (length * cell_cost(map.cell_clearance(nc, nr), footprint) as f64) as u64;
            next.push(((nc, nr), cost));
        }
        next
    };
    let (cells, _) = astar(&start_cell, successors, heuristic, |&cell| cell == goal_cell)?;
    let mut points: Vec<[f64; 2]> = cells.iter().map(|&(c, r)| map.centre(c, r)).collect();
    points[0] = start;
    *points.last_mut().expect("a path has its goal") = goal;
    Some(shortcut(map, &points, footprint))
}

/// The least clearance along the straight segment from `a` to `b`.
fn segment_clearance(map: &ClearanceMap, a: [f64; 2], b: [f64; 2]) -> f64 {
    let length = (b[0] - a[0]).hypot(b[1] - a[1]);
    let samples = (length / (0.5 * RESOLUTION)).ceil().max(1.0) as usize;
    (0..=samples)
        .map(|k| {
            let t = k as f64 / samples as f64;
            map.clearance_at([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
        })
        .fold(f64::INFINITY, f64::min)
}

/// How much clearance a shortcut may give up against the grid path it replaces (m): grid paths
/// zig-zag by a cell, so a straight segment through them dips a little below their vertices.
const SHORTCUT_SLACK: f64 = 0.03;

/// Replaces runs of grid steps by straight segments that keep as much clearance as the grid
/// path had (up to the preferred clearance, never below the hard one).
fn shortcut(map: &ClearanceMap, points: &[[f64; 2]], footprint: &BaseFootprint) -> Vec<[f64; 2]> {
    let mut out = vec![points[0]];
    let mut i = 0;
    while i + 1 < points.len() {
        let mut best = i + 1;
        let mut worst_on_path = f64::INFINITY;
        for j in i + 1..points.len() {
            worst_on_path = worst_on_path.min(map.clearance_at(points[j]));
            let needed =
                (worst_on_path.min(footprint.preferred) - SHORTCUT_SLACK).max(footprint.hard.min(worst_on_path));
            if segment_clearance(map, points[i], points[j]) >= needed {
                best = j;
            }
        }
        out.push(points[best]);
        i = best;
    }
    out
}

/// Length of a polyline.
pub fn path_length(points: &[[f64; 2]]) -> f64 {
    points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum()
}

/// The point at arc length `s` along a polyline (clamped to its ends), and the arc length of
/// the point of the polyline closest to `p`.
pub fn point_at(points: &[[f64; 2]], s: f64) -> [f64; 2] {
    let mut remaining = s.max(0.0);
    for w in points.windows(2) {
        let length = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if remaining <= length && length > 0.0 {
            let t = remaining / length;
            return [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
        }
        remaining -= length;
    }
    *points.last().expect("a path has points")
}

/// Arc length of the point of the polyline closest to `p`.
pub fn progress_of(points: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let (mut best, mut best_distance, mut travelled) = (0.0, f64::INFINITY, 0.0);
    for w in points.windows(2) {
        let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
        let length_sq = d[0] * d[0] + d[1] * d[1];
        let t = if length_sq > 0.0 {
            (((p[0] - w[0][0]) * d[0] + (p[1] - w[0][1]) * d[1]) / length_sq).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [w[0][0] + t * d[0], w[0][1] + t * d[1]];
        let distance = (p[0] - q[0]).hypot(p[1] - q[1]);
        if distance < best_distance {
            best_distance = distance;
            best = travelled + t * length_sq.sqrt();
        }
        travelled += length_sq.sqrt();
    }
    best
}

#[cfg(test)]
mod tests {
    use super::super::map::Footprint;
    use super::*;

    #[test]
    fn the_path_goes_around_an_obstacle_with_clearance() {
        let wall = Footprint::Rectangle { centre: [2.0, 0.0], axis: [1.0, 0.0], half: [0.2, 1.0] };
        let map = ClearanceMap::from_footprints(vec![wall], &[[0.0, 0.0], [4.0, 0.0]]);
        let footprint = BaseFootprint::default();
        let path = plan_path(&map, [0.0, 0.0], [4.0, 0.0], &footprint).expect("a way around");
        assert_eq!(path[0], [0.0, 0.0]);
        assert_eq!(*path.last().unwrap(), [4.0, 0.0]);
        for w in path.windows(2) {
            assert!(segment_clearance(&map, w[0], w[1]) >= footprint.hard, "{path:?}");
        }
        assert!(path.len() <= 5, "shortcut into a few segments: {path:?}");
        let length = path_length(&path);
        assert!(length > 4.0 && length < 6.5, "{length}");
        let mid = point_at(&path, 0.5 * length);
        assert!((progress_of(&path, mid) - 0.5 * length).abs() < 1e-6);
    }

    #[test]
    fn no_path_into_a_walled_room() {
        // a closed room around the goal, its walls 1.5 m from it
        let walls =
            [([4.0, 1.5], [1.7, 0.1]), ([4.0, -1.5], [1.7, 0.1]), ([2.4, 0.0], [0.1, 1.7]), ([5.6, 0.0], [0.1, 1.7])]
                .map(|(centre, half)| Footprint::Rectangle { centre, axis: [1.0, 0.0], half });
        let map = ClearanceMap::from_footprints(walls.to_vec(), &[[0.0, 0.0]]);
        assert!(plan_path(&map, [0.0, 0.0], [4.0, 0.0], &BaseFootprint::default()).is_none());
    }
}
