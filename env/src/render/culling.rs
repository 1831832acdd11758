//! View-frustum culling and front-to-back order: the geoms a camera cannot see dropped from a
//! scene before MuJoCo draws it, and the rest drawn nearest first.
//!
//! `mjr_render` draws every geom the scene holds, in the scene's order. On a software
//! rasteriser (llvmpipe) each one costs a draw call, vertex shading and clipping even when none
//! of it lands in the image, and the robot cameras see few of a scene's geoms (9 to 29 of the
//! two-table scene's 60). A geom whose bounding sphere lies wholly outside the camera's view
//! volume makes no fragment, so dropping it leaves every pixel as it was; that holds only while
//! nothing out of view can show in view, so a scene lit by a shadow-casting light or holding a
//! reflective geom is drawn whole. Drawing the opaque geoms nearest first lets the depth test
//! reject hidden fragments before they are shaded, and the nearest surface wins in any order
//! (`env/tests/render_culling.rs` compares every pixel with the whole scene drawn in its own
//! order). MuJoCo's renderer does neither on its own, hence this.

use mujoco_rs::mujoco_c::{mjtCatBit, mjtRndFlag, mjtStereo, mjvGLCamera, mjvScene};
use mujoco_rs::prelude::*;

/// Drops from `scene` (as `mjv_updateScene` left it for one camera) every model geom that lies
/// wholly outside that camera's view volume at the viewport's `aspect` (width / height), and
/// orders the opaque rest nearest first. Leaves the scene as it was where either could change a
/// pixel: shadows, reflections, stereo, a model transform or an orthographic camera.
pub(super) fn cull_and_order(scene: &mut MjvScene, aspect: f32) {
    let Some(volume) = ViewVolume::of(scene.ffi(), scene.geoms(), aspect) else {
        return;
    };
    // SAFETY: swapping whole geoms within the scene's first `ngeom` entries and lowering
    // `ngeom` leaves a valid scene of fewer geoms; `mjv_updateScene` rebuilds the list anyway.
    let geoms = unsafe { scene.geoms_mut() };
    let mut kept = 0;
    for index in 0..geoms.len() {
        let geom = &geoms[index];
        if !volume.excludes(geom) {
            geoms.swap(kept, index);
            kept += 1;
        }
    }
    // opaque geoms nearest first, so that the depth test rejects what they hide before it is
    // shaded; planes, which have no centre to sort by, and translucent geoms (which MuJoCo
    // sorts far to near itself) after them, in their order
    geoms[..kept].sort_by(|a, b| {
        let (a, b) = (volume.draw_key(a), volume.draw_key(b));
        a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
    });
    // SAFETY: `kept` is at most the current `ngeom`, which is within the allocated buffer.
    unsafe { scene.ffi_mut() }.ngeom = kept as i32;
}

/// A perspective camera's view volume in its own frame (x right, y up, z along the view).
#[derive(Debug, Clone)]
struct ViewVolume {
    camera: mjvGLCamera,
    right: [f32; 3],
    /// Outward unit normals of the four side planes, each through the camera's position.
    sides: [[f32; 3]; 4],
}

impl ViewVolume {
    /// The view volume of the scene's camera, or `None` where culling is not exact (`geoms`:
    /// the scene's geoms).
    fn of(scene: &mjvScene, geoms: &[MjvGeom], aspect: f32) -> Option<Self> {
        let flag = |f: mjtRndFlag| scene.flags[f as usize] != 0;
        let lights = &scene.lights[..scene.nlight as usize];
        let shadows = flag(mjtRndFlag::mjRND_SHADOW) && lights.iter().any(|l| l.castshadow != 0);
        let reflections = flag(mjtRndFlag::mjRND_REFLECTION) && geoms.iter().any(|g| g.reflectance > 0.0);
        if shadows
            || reflections
            || scene.stereo != mjtStereo::mjSTEREO_NONE as i32
            || scene.enabletransform != 0
            || scene.camera.iter().any(|eye| eye.orthographic != 0)
        {
            return None;
        }
        // the two eyes sit half the interpupillary distance to either side of the head; a
        // scene without stereo is drawn from their average (`mjr_render`)
        let camera = scene.camera[0].average_camera(&scene.camera[1]);
        if camera.frustum_near.is_nan() || camera.frustum_near <= 0.0 {
            return None;
        }
        let right = cross(camera.forward, camera.up);
        // `mjr_render` widens the frustum to the viewport's aspect when it has no width of its
        // own; the larger of the two bounds either way, on both sides of the centre
        let half_width = camera.frustum_width.max(0.5 * aspect * (camera.frustum_top - camera.frustum_bottom));
        let extent = camera.frustum_center.abs() + half_width;
        let near = camera.frustum_near;
        let sides = [
            unit([near, 0.0, -extent]),
            unit([-near, 0.0, -extent]),
            unit([0.0, near, -camera.frustum_top]),
            unit([0.0, -near, camera.frustum_bottom]),
        ];
        Some(Self { camera, right, sides })
    }

    /// Where `geom` falls in the draw order: opaque geoms with a bounding sphere first, by the
    /// depth of the sphere's nearest point.
    fn draw_key(&self, geom: &MjvGeom) -> (bool, f32) {
        let last = geom.transparent != 0 || geom.rgba[3] < 1.0 || !has_bound(geom.modelrbound);
        let depth = dot(sub(geom.pos, self.camera.pos), self.camera.forward) - geom.modelrbound;
        (last, if last { 0.0 } else { depth })
    }

    /// Whether `geom` is a model geom whose bounding sphere lies wholly outside the volume.
    /// Decorations and planes (no bounding radius) are always kept.
    fn excludes(&self, geom: &MjvGeom) -> bool {
        let radius = geom.modelrbound;
        if geom.category == mjtCatBit::mjCAT_DECOR as i32 || !has_bound(radius) {
            return false;
        }
        // a small margin for the float arithmetic of both sides
        let radius = radius * 1.01 + 1e-3;
        let camera = &self.camera;
        let offset = sub(geom.pos, camera.pos);
        let local = [dot(offset, self.right), dot(offset, camera.up), dot(offset, camera.forward)];
        let depth = local[2];
        depth + radius < camera.frustum_near
            || depth - radius > camera.frustum_far
            || self.sides.iter().any(|normal| dot(*normal, local) > radius)
    }
}

/// Whether a bounding radius bounds anything (planes and decorations have none: zero).
fn has_bound(radius: f32) -> bool {
    radius.is_finite() && radius > 0.0
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    let norm = dot(v, v).sqrt();
    [v[0] / norm, v[1] / norm, v[2] / norm]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at the origin looking along +x with z up, 90 degrees of vertical view.
    fn volume() -> ViewVolume {
        let camera = mjvGLCamera {
            pos: [0.0; 3],
            forward: [1.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            frustum_center: 0.0,
            frustum_width: 0.0,
            frustum_bottom: -0.01,
            frustum_top: 0.01,
            frustum_near: 0.01,
            frustum_far: 10.0,
            orthographic: 0,
        };
        // SAFETY: mjvScene is plain data; all zero is an empty scene (no geoms, no lights).
        let mut scene: mjvScene = unsafe { std::mem::zeroed() };
        scene.camera = [camera.clone(), camera];
        ViewVolume::of(&scene, &[], 1.0).expect("a plain perspective camera")
    }

    fn geom(pos: [f32; 3], radius: f32) -> MjvGeom {
        // SAFETY: mjvGeom is plain data; all zero is a valid (static, sphere-less) geom.
        let mut geom: MjvGeom = unsafe { std::mem::zeroed() };
        geom.pos = pos;
        geom.modelrbound = radius;
        geom.category = mjtCatBit::mjCAT_STATIC as i32;
        geom
    }

    #[test]
    fn geoms_in_view_or_crossing_its_edge_are_kept() {
        let v = volume();
        assert!(!v.excludes(&geom([2.0, 0.0, 0.0], 0.1)), "straight ahead");
        // 45 degrees to the side is the edge; a sphere beyond it but reaching over it stays
        assert!(!v.excludes(&geom([2.0, 2.1, 0.0], 0.1)));
        assert!(!v.excludes(&geom([2.0, 0.0, -2.1], 0.1)));
        assert!(!v.excludes(&geom([-0.05, 0.0, 0.0], 0.1)), "around the camera");
    }

    #[test]
    fn geoms_wholly_outside_are_dropped() {
        let v = volume();
        assert!(v.excludes(&geom([-1.0, 0.0, 0.0], 0.1)), "behind");
        assert!(v.excludes(&geom([2.0, 2.5, 0.0], 0.1)), "to the left");
        assert!(v.excludes(&geom([2.0, -2.5, 0.0], 0.1)), "to the right");
        assert!(v.excludes(&geom([2.0, 0.0, 2.5], 0.1)), "above");
        assert!(v.excludes(&geom([2.0, 0.0, -2.5], 0.1)), "below");
        assert!(v.excludes(&geom([10.5, 0.0, 0.0], 0.1)), "beyond the far plane");
    }

    #[test]
    fn planes_and_decorations_are_always_kept() {
        let v = volume();
        assert!(!v.excludes(&geom([-5.0, 0.0, 0.0], 0.0)), "no bounding radius");
        let decoration = MjvGeom { category: mjtCatBit::mjCAT_DECOR as i32, ..geom([-5.0, 0.0, 0.0], 0.1) };
        assert!(!v.excludes(&decoration));
    }
}
