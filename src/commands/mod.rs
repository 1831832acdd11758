//! One module per subcommand.

pub mod bench;
pub mod bench_policy;
pub mod bench_sweep;
pub mod choices;
pub mod collect;
pub mod dataset;
pub mod eval;
pub mod info;
pub mod render;
pub mod rollout;
pub mod teleop;
pub mod train;
pub mod train_keypose;
pub mod wbc_bench;

use m4d_controllers::Preset;

/// Refuses a list option that names one item twice (`--agents expert,expert`, two spellings of
/// one dataset folder), naming the option and the item; `key` says when two are the same.
pub fn refuse_repeats<T, K: PartialEq>(
    option: &str,
    items: &[T],
    key: impl Fn(&T) -> K,
    show: impl Fn(&T) -> String,
) -> anyhow::Result<()> {
    for (k, item) in items.iter().enumerate() {
        if items[..k].iter().any(|earlier| key(earlier) == key(item)) {
            anyhow::bail!("{option}: {} is listed twice; expected each once", show(item));
        }
    }
    Ok(())
}

/// The folder `path` resolves to, for telling whether two spellings name one folder (the path
/// itself when it cannot be resolved: its reader reports that).
pub fn same_folder_key(path: &std::path::Path) -> std::path::PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_owned())
}
use m4d_env::{EnvConfig, ObjectKind, Placement, SceneId, TaskId, VisualProfile};

/// Options shared by the commands that build an env.
#[derive(clap::Args, Debug, Clone)]
pub struct SceneArgs {
    /// Scene.
    #[arg(long, default_value = "two_table", value_parser = choices::scenes())]
    pub scene: SceneId,
    /// A task (sets the scene).
    #[arg(long, value_parser = choices::tasks())]
    pub task: Option<TaskId>,
    /// Goal placement of the task.
    #[arg(long, default_value = "nominal", value_parser = choices::placements())]
    pub placement: Placement,
    /// Load this MJCF file instead of the embedded scene (it must keep the scene's names).
    #[arg(long)]
    pub mjcf: Option<std::path::PathBuf>,
    /// Object in use.
    #[arg(long, default_value = "banana", value_parser = choices::objects())]
    pub object: ObjectKind,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 128)]
    pub size: usize,
    /// Visual profile.
    #[arg(long, default_value = "fast", value_parser = choices::profiles())]
    pub profile: VisualProfile,
    /// Cameras to render, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "wrist,front,rear")]
    pub cameras: Vec<String>,
}

impl SceneArgs {
    /// The env config these options describe.
    pub fn config(&self) -> EnvConfig {
        EnvConfig {
            scene: self.scene,
            task: self.task,
            placement: self.placement,
            mjcf: self.mjcf.clone(),
            object: self.object,
            cameras: self.cameras.clone(),
            image_width: self.size,
            image_height: self.size,
            profile: self.profile,
            ..EnvConfig::default()
        }
    }
}

/// The controller and task variant of the commands that run task episodes.
#[derive(clap::Args, Debug, Clone)]
pub struct EpisodeVariant {
    /// Controller preset that executes `ee_goal` (and teleoperation's `ee_twist`) actions
    /// (diff-ik: HoMeR's differential IK).
    #[arg(long, default_value = "rem-qp", value_parser = choices::controllers())]
    pub controller: Preset,
    /// Object.
    #[arg(long, default_value = "banana", value_parser = choices::objects())]
    pub object: ObjectKind,
    /// Goal placement.
    #[arg(long, default_value = "nominal", value_parser = choices::placements())]
    pub placement: Placement,
}

/// The run-folder options of the training commands (`train`, `train-keypose`).
#[derive(clap::Args, Debug, Clone)]
pub struct RunFolder {
    /// Run folder: checkpoints go here.
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Carry on the run in --out from its last checkpoint (an empty or missing --out starts
    /// one).
    #[arg(long)]
    pub resume: bool,
    /// Replace what --out holds (a checkpoint or another run) with a new run.
    #[arg(long, conflicts_with = "resume")]
    pub overwrite: bool,
    /// Train for this many steps instead of the config's `train_steps` (the same recipe run
    /// longer; the learning-rate schedule stretches with it and the run's config.json records
    /// the count).
    #[arg(long)]
    pub train_steps: Option<usize>,
    /// Write a checkpoint every this many steps (and at the end); at least 1.
    #[arg(long, default_value_t = 250, value_parser = clap::value_parser!(u64).range(1..))]
    pub save_every: u64,
}
