//! The agents crate's error type: env and policy errors carried with their source, and what
//! goes wrong in choosing agents, running episodes and sweeps.

use std::path::PathBuf;

use m4d_env::EnvError;
use m4d_policy::PolicyError;

/// Everything that can go wrong in the agents layer.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// An error of the environment.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A trained policy failed to load or to act.
    #[error("policy '{name}': {source}")]
    Policy {
        /// The agent's name.
        name: String,
        /// What the policy layer reported.
        #[source]
        source: PolicyError,
    },
    /// A name is neither a built-in agent, a trained policy nor a checkpoint folder.
    #[error("unknown agent '{name}'; valid: {}, or the path of a checkpoint folder", valid.join(", "))]
    UnknownAgent {
        /// The name given.
        name: String,
        /// The built-in and policy names.
        valid: Vec<String>,
    },
    /// A checkpoint folder does not hold what an agent needs.
    #[error("{}: {problem}", dir.display())]
    Checkpoint {
        /// The folder.
        dir: PathBuf,
        /// What is missing.
        problem: String,
    },
    /// An agent and the env it was given disagree on the action mode.
    #[error("agent '{agent}' sends '{sends}' actions but the env expects '{expects}'")]
    ActionModeMismatch {
        /// The agent's name.
        agent: String,
        /// The agent's action mode.
        sends: &'static str,
        /// The env's action mode.
        expects: &'static str,
    },
    /// An observation lacks what a policy reads, or has it in another form.
    #[error("policy '{policy}' needs {needs}, got {got}")]
    ObservationMismatch {
        /// The policy's name.
        policy: String,
        /// What it needs.
        needs: String,
        /// What the observation holds.
        got: String,
    },
    /// An option of an agent, a run or a sweep is out of its range.
    #[error("{option} {value}: {expected}")]
    InvalidOption {
        /// The option, as the command line spells it.
        option: &'static str,
        /// The value given.
        value: String,
        /// The valid range.
        expected: String,
    },
    /// A sweep folder cannot be used as asked.
    #[error("{}: {problem}", path.display())]
    SweepFolder {
        /// The folder.
        path: PathBuf,
        /// Why not.
        problem: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be written whole (the atomic writer reports the path).
    #[error(transparent)]
    Write(PolicyError),
    /// A file does not hold the JSON expected.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parse error.
        #[source]
        source: serde_json::Error,
    },
    /// An episode of a sweep failed.
    #[error("{task} with {agent} (seed {seed}): {source}")]
    Episode {
        /// Task name.
        task: &'static str,
        /// Agent name.
        agent: String,
        /// Episode seed.
        seed: u64,
        /// What failed.
        #[source]
        source: Box<AgentError>,
    },
    /// A demonstration could not be recorded as the dataset keeps it.
    #[error("recording the episode: {0}")]
    Recording(String),
    /// An observation lacks what the agent reads (a camera, depth, points in view).
    #[error("observation: {0}")]
    Observation(String),
    /// A worker thread of a sweep could not start or panicked.
    #[error("sweep worker: {0}")]
    Worker(String),
}

impl AgentError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| AgentError::Io { path, source }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = AgentError> = std::result::Result<T, E>;
