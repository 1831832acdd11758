//! The two 2D lidars: fans of rays cast in each lidar site's xy plane, on demand.
//!
//! Rays are cast only when the lidar observation is enabled, so stepping without it costs
//! nothing (rangefinder sensors would be evaluated on every physics step).

use crate::physics::Physics;

/// Field of view of each lidar fan (rad): 270 degrees, like the SICK microScan3.
pub const FIELD_OF_VIEW: f64 = 1.5 * std::f64::consts::PI;
/// Maximum range (m); misses report this value.
pub const MAX_RANGE: f64 = 10.0;

/// Ranges of both lidars, `beams` per fan, front then rear, each fan from right to left.
pub fn scan(physics: &mut Physics, beams: usize) -> Vec<f32> {
    let sites = physics.robot().lidar_sites;
    let base_body = physics.robot().base_body;
    let mut ranges = Vec::with_capacity(2 * beams);
    for site in sites {
        let origin = physics.data().site_xpos()[site];
        let m = physics.data().site_xmat()[site];
        let (x_axis, y_axis) = ([m[0], m[3], m[6]], [m[1], m[4], m[7]]);
        let directions: Vec<[f64; 3]> = (0..beams)
            .map(|i| {
                let t = if beams > 1 { i as f64 / (beams - 1) as f64 } else { 0.5 };
                let angle = -FIELD_OF_VIEW / 2.0 + t * FIELD_OF_VIEW;
                let (s, c) = angle.sin_cos();
                [c * x_axis[0] + s * y_axis[0], c * x_axis[1] + s * y_axis[1], c * x_axis[2] + s * y_axis[2]]
            })
            .collect();
        let (_, distances) =
            physics.data_mut().multi_ray(&origin, &directions, None, true, Some(base_body), MAX_RANGE, None);
        ranges.extend(
            distances.iter().map(|&d| if (0.0..=MAX_RANGE).contains(&d) { d as f32 } else { MAX_RANGE as f32 }),
        );
    }
    ranges
}
