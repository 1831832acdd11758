//! Coloured point clouds from depth images: each pixel of a camera's depth image lifted into
//! the world with the camera's intrinsics (its vertical field of view and the image size) and
//! pose, the points of several cameras fused, cropped to a workspace box, and thinned by
//! farthest point sampling (HoMeR's keypose policy reads 1024 such points).

use crate::error::{EnvError, Result};
use crate::physics::Physics;
use crate::render::CameraImage;

/// A point: world position (m) and colour (0..1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColoredPoint {
    /// World-frame position (m).
    pub xyz: [f64; 3],
    /// Red, green, blue in [0, 1].
    pub rgb: [f64; 3],
}

/// An axis-aligned box in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

impl Workspace {
    /// Whether `p` lies inside (bounds included).
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|k| (self.min[k]..=self.max[k]).contains(&p[k]))
    }

    /// The box of half extent `half` around `centre`.
    pub fn around(centre: [f64; 3], half: [f64; 3]) -> Self {
        Self { min: std::array::from_fn(|k| centre[k] - half[k]), max: std::array::from_fn(|k| centre[k] + half[k]) }
    }
}

/// The world points of `image` (rendered with depth) seen by its camera at the physics' current
/// state, inside `workspace`. Pixels at the far plane (nothing there) are dropped.
pub fn camera_points(physics: &Physics, image: &CameraImage, workspace: &Workspace) -> Result<Vec<ColoredPoint>> {
    let depth = image.depth.as_ref().ok_or_else(|| EnvError::InvalidConfig {
        field: "depth",
        value: format!("camera '{}' rendered without depth", image.camera),
        expected: "images rendered with depth (EnvConfig::depth = true)".into(),
    })?;
    let id = physics.robot().camera(&image.camera)?;
    let model = physics.model();
    let far = (model.vis().map.zfar * model.stat().extent as f32) as f64;
    let fovy = model.cam_fovy()[id].to_radians();
    let (w, h) = (image.width as f64, image.height as f64);
    let focal = 0.5 * h / (0.5 * fovy).tan();
    let position = physics.data().cam_xpos()[id];
    // columns of the camera's rotation: its x (right), y (up) and z (backwards) axes in the world
    let m = physics.data().cam_xmat()[id];
    let mut points = Vec::new();
    for v in 0..image.height {
        for u in 0..image.width {
            let index = v * image.width + u;
            let d = f64::from(depth[index]);
            if d >= 0.999 * far {
                continue;
            }
            // camera frame: x right, y up, looking along -z; image rows run top to bottom
            let x = (u as f64 + 0.5 - 0.5 * w) / focal * d;
            let y = -(v as f64 + 0.5 - 0.5 * h) / focal * d;
            let z = -d;
            let xyz: [f64; 3] =
                std::array::from_fn(|r| position[r] + m[3 * r] * x + m[3 * r + 1] * y + m[3 * r + 2] * z);
            if workspace.contains(&xyz) {
                let rgb = std::array::from_fn(|c| f64::from(image.rgb[3 * index + c]) / 255.0);
                points.push(ColoredPoint { xyz, rgb });
            }
        }
    }
    Ok(points)
}

/// Farthest point sampling: `n` of `points` (all of them when there are fewer), starting from
/// the first and adding each time the point farthest from those chosen. Deterministic.
pub fn farthest_point_sample(points: &[ColoredPoint], n: usize) -> Vec<ColoredPoint> {
    if points.len() <= n {
        return points.to_vec();
    }
    let distance = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>();
    let mut nearest = vec![f64::INFINITY; points.len()];
    let mut chosen = Vec::with_capacity(n);
    let mut next = 0;
    for _ in 0..n {
        chosen.push(points[next]);
        let picked = points[next].xyz;
        let mut farthest = (0, -1.0);
        for (i, point) in points.iter().enumerate() {
            nearest[i] = nearest[i].min(distance(&point.xyz, &picked));
            if nearest[i] > farthest.1 {
                farthest = (i, nearest[i]);
            }
        }
        next = farthest.0;
    }
    chosen
}

/// The fused point cloud of `images` (each rendered with depth), cropped to `workspace` and
/// sampled down to `n` points.
pub fn fused_point_cloud(
    physics: &Physics,
    images: &[CameraImage],
    workspace: &Workspace,
    n: usize,
) -> Result<Vec<ColoredPoint>> {
    let mut points = Vec::new();
    for image in images {
        points.extend(camera_points(physics, image, workspace)?);
    }
    Ok(farthest_point_sample(&points, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn farthest_point_sampling_spreads_and_keeps_every_point_close() {
        let points: Vec<ColoredPoint> = (0..400)
            .map(|i| ColoredPoint { xyz: [(i % 20) as f64 * 0.01, (i / 20) as f64 * 0.01, 0.0], rgb: [0.0; 3] })
            .collect();
        let sample = farthest_point_sample(&points, 16);
        assert_eq!(sample.len(), 16);
        assert_eq!(sample[0], points[0]);
        assert_eq!(sample[1].xyz, [0.19, 0.19, 0.0], "the opposite corner comes second");
        // no point is farther from the sample than a sample point's spacing on a 4 x 4 grid
        for p in &points {
            let d = sample.iter().map(|s| (0..3).map(|k| (p.xyz[k] - s.xyz[k]).powi(2)).sum::<f64>().sqrt());
            assert!(d.fold(f64::INFINITY, f64::min) < 0.06, "{:?}", p.xyz);
        }
        assert_eq!(farthest_point_sample(&points[..5], 16).len(), 5);
        assert_eq!(farthest_point_sample(&points, 16), sample, "deterministic");
    }
}
