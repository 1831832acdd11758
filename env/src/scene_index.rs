//! Ids of the scene elements that tasks and agents read, looked up once when the model loads
//! (as [`crate::robot::RobotIndex`] does for the robot): the objects, the finger pads, the
//! obstacles, the named goal bodies and sites, the door, and the table tops with their
//! heights and extents, read from the compiled MJCF.

use mujoco_rs::prelude::{MjData, MjModel, MjtGeomBase, MjtObjBase};

use crate::error::{EnvError, Result};
use crate::objects::ObjectKind;

/// The body and free joint of one graspable object.
#[derive(Debug, Clone, Copy, Default)]
pub struct ObjectIds {
    /// Body id.
    pub body: usize,
    /// Free joint id.
    pub joint: usize,
    /// Index of the joint's first velocity in `qvel`.
    pub dof_adr: usize,
}

/// The microwave door of the kitchen.
#[derive(Debug, Clone, Copy)]
pub struct DoorIds {
    /// The hinge joint.
    pub joint: usize,
    /// Index of the hinge angle in `qpos`.
    pub qpos_adr: usize,
    /// The door body.
    pub body: usize,
    /// The site the gripper takes the handle at.
    pub handle_site: usize,
}

/// A flat support the objects rest on: a box site named `<table>_surface` at its top.
#[derive(Debug, Clone)]
pub struct Surface {
    /// The site's name (`table_a_surface`, `counter_surface`, ...).
    pub name: String,
    /// The site id.
    pub site: usize,
    /// Height of the top (m).
    pub height: f64,
    /// Its extent in the plane: (x0, y0, x1, y1) (m), for axis-aligned sites.
    pub extent: [f64; 4],
}

/// Names of the bodies (goals and furniture) and sites the tasks and agents look up.
const BODIES: [&str; 10] = [
    "container",
    "pot",
    "target_mark",
    "table_a",
    "table_b",
    "table",
    "counter",
    "stove",
    "microwave",
    "microwave_door",
];
const SITES: [&str; 4] = ["container_inside", "pot_inside", "target_zone", "handle_grasp"];

/// The scene's elements, resolved once.
#[derive(Debug, Clone, Default)]
pub struct SceneIndex {
    source_name: String,
    objects: [ObjectIds; 3],
    /// The left and right finger pad geoms.
    pub finger_pads: [usize; 2],
    /// The obstacle bodies `obstacle_0`, `obstacle_1`, ... in order.
    pub obstacles: Vec<usize>,
    /// The table tops, in model order.
    pub surfaces: Vec<Surface>,
    /// The door, in scenes that have one.
    pub door: Option<DoorIds>,
    bodies: Vec<(&'static str, usize)>,
    sites: Vec<(&'static str, usize)>,
}

impl SceneIndex {
    /// Looks the elements up in the model of `data`, after a forward pass (for the table tops,
    /// which are static); `source_name` names the model in errors.
    pub fn new(data: &MjData<Box<MjModel>>, source_name: &str) -> Result<Self> {
        let model = data.model();
        let missing = |kind: &'static str, name: &str| EnvError::MissingElement {
            source_name: source_name.to_owned(),
            kind,
            name: name.to_owned(),
        };
        let id = |obj: MjtObjBase, name: &str| model.name_to_id(obj, name);
        let object = |kind: ObjectKind| -> Result<ObjectIds> {
            let joint = id(MjtObjBase::mjOBJ_JOINT, kind.name()).ok_or_else(|| missing("free joint", kind.name()))?;
            let body = id(MjtObjBase::mjOBJ_BODY, kind.name()).ok_or_else(|| missing("body", kind.name()))?;
            Ok(ObjectIds { body, joint, dof_adr: model.jnt_dofadr()[joint] as usize })
        };
        let objects = [object(ObjectKind::ALL[0])?, object(ObjectKind::ALL[1])?, object(ObjectKind::ALL[2])?];
        let pad = |name: &str| id(MjtObjBase::mjOBJ_GEOM, name).ok_or_else(|| missing("geom", name));
        let finger_pads = [pad("finger_left_pad")?, pad("finger_right_pad")?];
        let obstacles = (0..).map_while(|k| id(MjtObjBase::mjOBJ_BODY, &format!("obstacle_{k}"))).collect();
        let bodies: Vec<_> = BODIES.iter().filter_map(|n| Some((*n, id(MjtObjBase::mjOBJ_BODY, n)?))).collect();
        let sites: Vec<_> = SITES.iter().filter_map(|n| Some((*n, id(MjtObjBase::mjOBJ_SITE, n)?))).collect();
        let door = match id(MjtObjBase::mjOBJ_JOINT, "door") {
            Some(joint) => Some(DoorIds {
                joint,
                qpos_adr: model.jnt_qposadr()[joint] as usize,
                body: id(MjtObjBase::mjOBJ_BODY, "microwave_door").ok_or_else(|| missing("body", "microwave_door"))?,
                handle_site: id(MjtObjBase::mjOBJ_SITE, "handle_grasp")
                    .ok_or_else(|| missing("site", "handle_grasp"))?,
            }),
            None => None,
        };
        let surfaces = (0..model.ffi().nsite as usize)
            .filter_map(|site| {
                let name = model.id_to_name(MjtObjBase::mjOBJ_SITE, site)?;
                (name.ends_with("_surface") && model.site_type()[site] == MjtGeomBase::mjGEOM_BOX).then(|| {
                    let [x, y, z] = data.site_xpos()[site];
                    let [hx, hy, _] = model.site_size()[site];
                    Surface { name: name.to_owned(), site, height: z, extent: [x - hx, y - hy, x + hx, y + hy] }
                })
            })
            .collect();
        Ok(Self { source_name: source_name.to_owned(), objects, finger_pads, obstacles, surfaces, door, bodies, sites })
    }

    /// The ids of `object`.
    pub fn object(&self, object: ObjectKind) -> ObjectIds {
        self.objects[ObjectKind::ALL.iter().position(|k| *k == object).expect("every object is listed")]
    }

    /// The body `name` (a goal body, a table, the door), or an error naming what the scene lacks.
    pub fn body(&self, name: &str) -> Result<usize> {
        self.lookup(&self.bodies, "body", name)
    }

    /// The site `name` (a goal region, the handle), or an error naming what the scene lacks.
    pub fn site(&self, name: &str) -> Result<usize> {
        self.lookup(&self.sites, "site", name)
    }

    /// The table top `name` (e.g. `table_a_surface`), or an error naming what the scene lacks.
    pub fn surface(&self, name: &str) -> Result<&Surface> {
        self.surfaces.iter().find(|s| s.name == name).ok_or_else(|| self.missing("site", name))
    }

    /// The door, or an error if the scene has none.
    pub fn door(&self) -> Result<&DoorIds> {
        self.door.as_ref().ok_or_else(|| self.missing("joint", "door"))
    }

    fn lookup(&self, table: &[(&'static str, usize)], kind: &'static str, name: &str) -> Result<usize> {
        table.iter().find(|(n, _)| *n == name).map(|(_, id)| *id).ok_or_else(|| self.missing(kind, name))
    }

    fn missing(&self, kind: &'static str, name: &str) -> EnvError {
        EnvError::MissingElement { source_name: self.source_name.clone(), kind, name: name.to_owned() }
    }
}
