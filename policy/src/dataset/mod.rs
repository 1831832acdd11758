//! Demonstration datasets: a folder of episode files (one per episode, written atomically)
//! and an `index.json` that lists them with their checksums. A collection run that is killed
//! keeps every finished episode; `--resume` carries on without redoing or duplicating any.

mod episode_error;
mod episode_file;
pub mod keyposes;

pub use episode_error::EpisodeFileError;
pub use episode_file::{
    EE_GOAL_LEN, EpisodeData, EpisodeMeta, FORMAT as EPISODE_FORMAT, JOINT_VELOCITY_LEN, POINT_LEN, PROPRIO_FIELDS,
};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::atomic::write_atomic;
use crate::error::{PolicyError, Result};

/// Layout version of the index.
pub const INDEX_FORMAT: &str = "m4d-dataset/1";
/// The index file's name.
pub const INDEX_FILE: &str = "index.json";

/// What every episode of a dataset shares.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetSpec {
    /// Task name.
    pub task: String,
    /// Object name.
    pub object: String,
    /// Placement name.
    pub placement: String,
    /// The agent that acted.
    pub agent: String,
    /// The controller preset that executed `ee_goal` actions.
    pub controller: String,
    /// Camera names.
    pub cameras: Vec<String>,
    /// Image width and height (px).
    pub image_size: [usize; 2],
    /// Env step period (s).
    pub env_dt: f64,
    /// Standard deviation (m) of the noise added to the demonstrator's TCP goal before it was
    /// executed (0: clean demonstrations). The `ee_goal` labels are the demonstrator's own
    /// goals; the `joint_velocity` labels are the demonstrator's too when
    /// `joint_velocity_relabelled`, else what the controller did with the noisy goals.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub goal_noise: f64,
    /// The agent that drove the robot when it was not `agent` (DAgger): `agent` labelled the
    /// states the driver visited. The `ee_goal` labels are `agent`'s; the `joint_velocity`
    /// labels are `agent`'s too when `joint_velocity_relabelled`, else what the controller did
    /// with the driver's actions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// Whether the `joint_velocity` labels of a noise-injected or driven dataset are the
    /// demonstrator's: the command its own goal would have made at each state, simulated and
    /// undone before the executed action was stepped. Datasets collected before the
    /// look-ahead existed hold the executed commands (false).
    #[serde(default, skip_serializing_if = "is_false")]
    pub joint_velocity_relabelled: bool,
    /// Points of each point cloud recorded with the episodes (0: none; HoMeR's keypose policy
    /// reads them).
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub cloud_points: usize,
}

/// Whether a count is zero (datasets without point clouds leave it out of `index.json`).
fn is_zero_count(value: &usize) -> bool {
    *value == 0
}

/// Whether a flag is off (datasets whose labels need no flag leave it out of `index.json`).
fn is_false(value: &bool) -> bool {
    !*value
}

/// Whether a noise level is zero (clean demonstrations leave it out of `index.json`).
fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

impl DatasetSpec {
    /// The spec of expert demonstrations of `task` without cameras (banana, nominal placement,
    /// ReM-QP, 0.1 s steps), with point clouds of `cloud_points` points: for labels and point
    /// clouds that need no images.
    pub fn bare(task: &str, cloud_points: usize) -> Self {
        Self {
            task: task.into(),
            object: "banana".into(),
            placement: "nominal".into(),
            agent: "expert".into(),
            controller: "rem-qp".into(),
            cameras: vec![],
            image_size: [1, 1],
            env_dt: 0.1,
            goal_noise: 0.0,
            driver: None,
            joint_velocity_relabelled: false,
            cloud_points,
        }
    }

    /// The description of a new episode `seed` of this dataset, before it is run (no steps,
    /// not yet successful).
    pub fn episode_meta(&self, seed: u64) -> EpisodeMeta {
        EpisodeMeta {
            format: EPISODE_FORMAT.into(),
            task: self.task.clone(),
            object: self.object.clone(),
            placement: self.placement.clone(),
            agent: self.agent.clone(),
            seed,
            success: false,
            collided: false,
            steps: 0,
            env_dt: self.env_dt,
            cameras: self.cameras.clone(),
            image_size: self.image_size,
            phases: Vec::new(),
            cloud_points: self.cloud_points,
        }
    }
}

/// One episode in the index.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndexEntry {
    /// File name inside the dataset folder.
    pub file: String,
    /// Episode seed.
    pub seed: u64,
    /// Steps recorded.
    pub steps: usize,
    /// The task succeeded.
    pub success: bool,
    /// A collision happened.
    pub collided: bool,
    /// CRC-32 of the file's bytes.
    pub crc32: u32,
}

/// The dataset index (`index.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetIndex {
    /// Layout version ([`INDEX_FORMAT`]).
    pub format: String,
    /// What the episodes share.
    pub spec: DatasetSpec,
    /// The episodes, by seed.
    pub episodes: Vec<IndexEntry>,
}

/// The file name of episode `seed`.
pub fn episode_file_name(seed: u64) -> String {
    format!("episode_{seed:06}.safetensors")
}

fn bad(path: &Path, reason: impl Into<String>) -> PolicyError {
    PolicyError::File { path: path.to_owned(), reason: reason.into() }
}

fn read_index(dir: &Path) -> Result<DatasetIndex> {
    let path = dir.join(INDEX_FILE);
    let text = std::fs::read_to_string(&path).map_err(PolicyError::io(&path, "read"))?;
    let index: DatasetIndex = serde_json::from_str(&text).map_err(|e| bad(&path, e.to_string()))?;
    if index.format != INDEX_FORMAT {
        return Err(bad(&path, format!("format '{}', expected '{INDEX_FORMAT}'", index.format)));
    }
    let (mut seeds, mut files) = (std::collections::HashSet::new(), std::collections::HashSet::new());
    for (k, entry) in index.episodes.iter().enumerate() {
        // a plain file name inside the dataset: no folders, no way out of it
        let components: Vec<_> = Path::new(&entry.file).components().collect();
        if !matches!(components.as_slice(), [std::path::Component::Normal(_)]) || !entry.file.ends_with(".safetensors")
        {
            return Err(bad(
                &path,
                format!(
                    "episodes[{k}].file = {:?}: expected the name of a .safetensors file in the dataset folder",
                    entry.file
                ),
            ));
        }
        if !seeds.insert(entry.seed) {
            return Err(bad(&path, format!("episodes[{k}]: seed {} is listed twice", entry.seed)));
        }
        if !files.insert(entry.file.as_str()) {
            return Err(bad(&path, format!("episodes[{k}].file = {:?} is listed twice", entry.file)));
        }
    }
    Ok(index)
}

/// A dataset being written.
#[derive(Debug)]
pub struct DatasetWriter {
    dir: PathBuf,
    index: DatasetIndex,
    /// The dataset's lock, held while the writer lives: a second writer is refused.
    lock: crate::folder_lock::FolderLock,
    /// What `open` made that was not there before: the folder, the index.
    made: Made,
}

/// What [`DatasetWriter::open`] made, so that [`DatasetWriter::abandon_if_unused`] can take it
/// away again.
#[derive(Debug, Clone, Copy)]
struct Made {
    folder: bool,
    index: bool,
}

impl DatasetWriter {
    /// Starts a dataset in `dir`, which must be empty or absent, or with `resume` carries on
    /// the dataset there (same spec): episode files that a killed run finished but did not
    /// index are validated and indexed, index entries whose file is gone are dropped, and
    /// leftover temporary files are removed.
    pub fn open(dir: &Path, spec: DatasetSpec, resume: bool) -> Result<Self> {
        let made_folder = !dir.exists();
        let lock = crate::folder_lock::FolderLock::acquire(dir)?;
        let made = Made { folder: made_folder, index: !dir.join(INDEX_FILE).exists() };
        match Self::index_to_write(dir, spec, resume) {
            Ok(index) => {
                let writer = Self { dir: dir.to_owned(), index, lock, made };
                writer.write_index()?;
                Ok(writer)
            }
            Err(error) => {
                // a refusal leaves the folder as it was
                lock.abandon();
                Err(error)
            }
        }
    }

    /// The index the writer of `dir` starts from: empty for a new dataset, the reconciled one
    /// of a resumed dataset (see [`DatasetWriter::open`]), or the reason `dir` is refused.
    fn index_to_write(dir: &Path, spec: DatasetSpec, resume: bool) -> Result<DatasetIndex> {
        let names: Vec<String> = std::fs::read_dir(dir)
            .map_err(PolicyError::io(dir, "list the folder"))?
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .filter(|name| name != crate::folder_lock::LOCK_FILE)
            .collect();
        let has_index = names.iter().any(|n| n == INDEX_FILE);
        if !resume {
            if !names.is_empty() {
                return Err(PolicyError::DatasetFolder {
                    dir: dir.to_owned(),
                    problem: format!(
                        "is not empty ({} entries); pass --resume to carry on the dataset there, or choose another folder",
                        names.len()
                    ),
                });
            }
            return Ok(DatasetIndex { format: INDEX_FORMAT.into(), spec, episodes: Vec::new() });
        }
        if !has_index {
            if names.iter().any(|n| !n.starts_with('.')) {
                return Err(PolicyError::DatasetFolder {
                    dir: dir.to_owned(),
                    problem: format!("holds files but no {INDEX_FILE}: it is not a dataset to resume"),
                });
            }
            return Self::index_to_write(dir, spec, false);
        }
        let mut index = read_index(dir)?;
        if index.spec != spec {
            return Err(PolicyError::DatasetFolder {
                dir: dir.to_owned(),
                problem: format!(
                    "was collected with other settings than this run's ({}); collect into another folder",
                    crate::differences::describe_differences(&index.spec, &spec)
                ),
            });
        }
        // reconcile the index with the files: an indexed episode whose file is missing or no
        // longer whole is dropped from the index (and so collected again); a corrupt file is
        // kept beside the dataset as `<name>.corrupt` for inspection
        let spec = index.spec.clone();
        index.episodes.retain(|e| {
            let path = dir.join(&e.file);
            if !path.is_file() {
                return false;
            }
            match check_episode(&path, e, &spec) {
                Ok(_) => true,
                Err(reason) => {
                    let aside = dir.join(format!("{}.corrupt", e.file));
                    tracing::warn!("{}: {reason}; moved to {} and collected again", path.display(), aside.display());
                    let _ = std::fs::rename(&path, &aside);
                    false
                }
            }
        });
        for name in &names {
            let path = dir.join(name);
            if name.starts_with('.') && name.contains(".tmp") {
                let _ = std::fs::remove_file(&path);
                continue;
            }
            if !name.ends_with(".safetensors") || !path.is_file() || index.episodes.iter().any(|e| &e.file == name) {
                continue;
            }
            // finished but not indexed: keep it if it is whole and belongs to this dataset
            let bytes = std::fs::read(&path).map_err(PolicyError::io(&path, "read"))?;
            match EpisodeData::from_bytes(&bytes) {
                Ok(data) if name == &episode_file_name(data.meta.seed) => {
                    index.episodes.push(entry(name, &data, &bytes));
                }
                Ok(_) | Err(_) => {
                    tracing::warn!("{}: not a valid episode of this dataset; removed", path.display());
                    let _ = std::fs::remove_file(&path);
                }
            }
        }
        index.episodes.sort_by_key(|e| e.seed);
        Ok(index)
    }

    /// Closes a writer that recorded nothing, leaving the folder as it was before
    /// [`DatasetWriter::open`]: the index, the lock file and the folder go if the open made
    /// them. For a session that could not start after its dataset was opened (a teleoperation
    /// window that did not open, say). A writer that holds episodes is closed as it is.
    pub fn abandon_if_unused(self) {
        if !self.index.episodes.is_empty() {
            return;
        }
        if self.made.index {
            let _ = std::fs::remove_file(self.dir.join(INDEX_FILE));
        }
        self.lock.abandon();
        if self.made.folder {
            // only if empty: nothing else of the user's can go
            let _ = std::fs::remove_dir(&self.dir);
        }
    }

    /// The dataset's folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The index as it stands.
    pub fn index(&self) -> &DatasetIndex {
        &self.index
    }

    /// Whether episode `seed` is already in the dataset.
    pub fn has(&self, seed: u64) -> bool {
        self.index.episodes.iter().any(|e| e.seed == seed)
    }

    /// Writes one episode file (atomically) and then the updated index (atomically).
    pub fn add(&mut self, data: &EpisodeData) -> Result<()> {
        if self.has(data.meta.seed) {
            return Err(PolicyError::DuplicateEpisode { seed: data.meta.seed });
        }
        self.write_episode(data, &data.to_bytes()?)
    }

    /// Writes episode `data` encoded as `bytes`, then the index.
    fn write_episode(&mut self, data: &EpisodeData, bytes: &[u8]) -> Result<()> {
        let name = episode_file_name(data.meta.seed);
        write_atomic(&self.dir.join(&name), bytes)?;
        self.index.episodes.push(entry(&name, data, bytes));
        self.index.episodes.sort_by_key(|e| e.seed);
        self.write_index()
    }

    /// Adds an episode given as the bytes of its file (as a worker elsewhere sends it): it
    /// must be a whole episode of this dataset (task, agent, cameras, image size), not yet in
    /// it; then it is written as [`DatasetWriter::add`] writes. Returns its seed.
    pub fn add_encoded(&mut self, bytes: &[u8]) -> Result<u64> {
        let data = EpisodeData::from_bytes(bytes).map_err(|reason| PolicyError::DatasetFolder {
            dir: self.dir.clone(),
            problem: format!("was sent an episode that does not decode: {reason}"),
        })?;
        let (m, spec) = (&data.meta, &self.index.spec);
        if m.task != spec.task || m.cameras != spec.cameras || m.image_size != spec.image_size || m.agent != spec.agent
        {
            return Err(PolicyError::DatasetFolder {
                dir: self.dir.clone(),
                problem: format!(
                    "was sent episode seed {} of task '{}' by '{}' with cameras {:?} at {:?} px; the dataset holds '{}' by '{}' with {:?} at {:?} px",
                    m.seed,
                    m.task,
                    m.agent,
                    m.cameras,
                    m.image_size,
                    spec.task,
                    spec.agent,
                    spec.cameras,
                    spec.image_size
                ),
            });
        }
        if self.has(m.seed) {
            return Err(PolicyError::DuplicateEpisode { seed: m.seed });
        }
        self.write_episode(&data, bytes)?;
        Ok(data.meta.seed)
    }

    fn write_index(&self) -> Result<()> {
        let text = serde_json::to_string_pretty(&self.index).expect("a dataset index serializes");
        write_atomic(&self.dir.join(INDEX_FILE), text.as_bytes())
    }
}

fn entry(name: &str, data: &EpisodeData, bytes: &[u8]) -> IndexEntry {
    IndexEntry {
        file: name.to_owned(),
        seed: data.meta.seed,
        steps: data.meta.steps,
        success: data.meta.success,
        collided: data.meta.collided,
        crc32: crc32fast::hash(bytes),
    }
}

/// What `m4d dataset info` reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DatasetSummary {
    /// The shared spec.
    pub spec: DatasetSpec,
    /// Episodes in the index.
    pub episodes: usize,
    /// Of those, successful ones.
    pub successes: usize,
    /// Of those, with a collision.
    pub collisions: usize,
    /// Steps over all valid episodes.
    pub steps: usize,
    /// Steps per phase over all valid episodes.
    pub phase_steps: BTreeMap<String, usize>,
    /// Point clouds over all valid episodes.
    pub clouds: usize,
    /// Bytes of the valid episode files.
    pub bytes: u64,
    /// Files that failed validation, with the reason.
    pub invalid: Vec<(String, String)>,
}

/// Reads the index of `dir` and validates every episode file it lists: present, checksum,
/// layout, and agreement with the index and the dataset spec.
pub fn validate(dir: &Path) -> Result<DatasetSummary> {
    let index = read_index(dir)?;
    let mut summary = DatasetSummary {
        spec: index.spec.clone(),
        episodes: index.episodes.len(),
        successes: index.episodes.iter().filter(|e| e.success).count(),
        collisions: index.episodes.iter().filter(|e| e.collided).count(),
        steps: 0,
        phase_steps: BTreeMap::new(),
        clouds: 0,
        bytes: 0,
        invalid: Vec::new(),
    };
    for entry in &index.episodes {
        let path = dir.join(&entry.file);
        match check_episode(&path, entry, &index.spec) {
            Ok((data, bytes)) => {
                summary.steps += data.meta.steps;
                summary.clouds += data.cloud_steps.len();
                summary.bytes += bytes;
                for &p in &data.phase {
                    *summary.phase_steps.entry(data.meta.phases[p as usize].clone()).or_default() += 1;
                }
            }
            Err(reason) => summary.invalid.push((entry.file.clone(), reason.to_string())),
        }
    }
    Ok(summary)
}

/// The index of the dataset in `dir` (checked: format, file names, no seed or file twice).
pub fn index(dir: &Path) -> Result<DatasetIndex> {
    read_index(dir)
}

/// Reads episode `seed` of the dataset in `dir`, checked against the index (checksum, seed,
/// steps) and the dataset's spec.
pub fn read_episode(dir: &Path, seed: u64) -> Result<EpisodeData> {
    let index = read_index(dir)?;
    let path = dir.join(INDEX_FILE);
    let entry = index
        .episodes
        .iter()
        .find(|e| e.seed == seed)
        .ok_or_else(|| bad(&path, format!("lists no episode with seed {seed}")))?;
    let file = dir.join(&entry.file);
    check_episode(&file, entry, &index.spec).map(|(data, _)| data).map_err(|reason| bad(&file, reason.to_string()))
}

/// Loads every episode of a dataset, refusing it if any file is invalid.
pub fn load_episodes(dir: &Path) -> Result<(DatasetSpec, Vec<EpisodeData>)> {
    let index = read_index(dir)?;
    let mut episodes = Vec::with_capacity(index.episodes.len());
    for entry in &index.episodes {
        let path = dir.join(&entry.file);
        let (data, _) = check_episode(&path, entry, &index.spec).map_err(|reason| bad(&path, reason.to_string()))?;
        episodes.push(data);
    }
    Ok((index.spec, episodes))
}

fn check_episode(
    path: &Path,
    entry: &IndexEntry,
    spec: &DatasetSpec,
) -> std::result::Result<(EpisodeData, u64), EpisodeFileError> {
    let bytes = std::fs::read(path).map_err(EpisodeFileError::Read)?;
    let crc = crc32fast::hash(&bytes);
    if crc != entry.crc32 {
        return Err(EpisodeFileError::Checksum { found: crc, indexed: entry.crc32 });
    }
    let data = EpisodeData::from_bytes(&bytes)?;
    let m = &data.meta;
    if m.seed != entry.seed || m.steps != entry.steps || m.success != entry.success {
        return Err(EpisodeFileError::IndexMismatch);
    }
    if m.task != spec.task || m.cameras != spec.cameras || m.image_size != spec.image_size || m.agent != spec.agent {
        return Err(EpisodeFileError::SpecMismatch);
    }
    if m.cloud_points != spec.cloud_points {
        return Err(EpisodeFileError::CloudPoints { found: m.cloud_points, expected: spec.cloud_points });
    }
    Ok((data, bytes.len() as u64))
}
