//! The MJCF assets: the scenes the project ships, embedded in the binary so that `m4d` works
//! from anywhere, and loading from files for users who edit or add their own.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_auxiliary::MjVfs;

use crate::error::{EnvError, Result, parse_named};

/// Every MJCF file of `mjcf/`, by its path relative to that folder.
const EMBEDDED_MJCF: &[(&str, &str)] = &[
    ("robot/darko.xml", include_str!("../../mjcf/robot/darko.xml")),
    ("objects/banana.xml", include_str!("../../mjcf/objects/banana.xml")),
    ("objects/croissant.xml", include_str!("../../mjcf/objects/croissant.xml")),
    ("objects/eggplant.xml", include_str!("../../mjcf/objects/eggplant.xml")),
    ("scenes/common.xml", include_str!("../../mjcf/scenes/common.xml")),
    ("scenes/two_table.xml", include_str!("../../mjcf/scenes/two_table.xml")),
    ("scenes/kitchen.xml", include_str!("../../mjcf/scenes/kitchen.xml")),
];

/// The scenes the project ships.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneId {
    /// Table A with the object, Table B with the container, optional obstacles.
    TwoTable,
    /// Counter, cabinets, stove with a pot, microwave with a hinged door, table, obstacles.
    Kitchen,
}

impl SceneId {
    /// Every shipped scene.
    pub const ALL: [SceneId; 2] = [SceneId::TwoTable, SceneId::Kitchen];

    /// The scene's name as used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            SceneId::TwoTable => "two_table",
            SceneId::Kitchen => "kitchen",
        }
    }

    /// Path of the scene file relative to `mjcf/`.
    pub fn relative_path(self) -> &'static str {
        match self {
            SceneId::TwoTable => "scenes/two_table.xml",
            SceneId::Kitchen => "scenes/kitchen.xml",
        }
    }

    /// Parses a scene name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("scene", name, &Self::ALL, Self::name)
    }
}

impl std::fmt::Display for SceneId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where a model comes from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelSource {
    /// One of the shipped scenes, from the copy embedded in the binary.
    Embedded(SceneId),
    /// An MJCF file on disk (its includes resolve relative to its folder).
    File(PathBuf),
}

impl ModelSource {
    /// A name for messages: the scene name or the file path.
    pub fn display_name(&self) -> String {
        match self {
            ModelSource::Embedded(scene) => format!("embedded scene '{}'", scene.relative_path()),
            ModelSource::File(path) => path.display().to_string(),
        }
    }

    /// Compiles the model with MuJoCo.
    pub fn load(&self) -> Result<MjModel> {
        match self {
            ModelSource::Embedded(scene) => load_embedded(scene.relative_path()),
            ModelSource::File(path) => load_file(path),
        }
    }
}

fn load_embedded(relative_path: &str) -> Result<MjModel> {
    let invalid =
        |message: String| EnvError::MjcfInvalid { source_name: format!("embedded scene '{relative_path}'"), message };
    let mut vfs = MjVfs::new();
    for (name, text) in EMBEDDED_MJCF {
        vfs.add_from_buffer(name, text.as_bytes()).map_err(|e| invalid(e.to_string()))?;
    }
    MjModel::from_xml_vfs(relative_path, &vfs).map_err(|e| invalid(model_error_message(e)))
}

fn load_file(path: &Path) -> Result<MjModel> {
    std::fs::metadata(path).map_err(|e| EnvError::MjcfUnreadable { path: path.to_owned(), reason: e.to_string() })?;
    MjModel::from_xml(path)
        .map_err(|e| EnvError::MjcfInvalid { source_name: path.display().to_string(), message: model_error_message(e) })
}

fn model_error_message(error: mujoco_rs::error::MjModelError) -> String {
    match error {
        mujoco_rs::error::MjModelError::LoadFailed(message) => message,
        other => other.to_string(),
    }
}
