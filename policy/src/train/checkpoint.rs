//! Checkpoints: `config.json`, `normalizer.json` and `model.safetensors` (the EMA weights), each
//! written atomically, plus `train_state.safetensors` and `train_state.json` (raw weights and
//! the step) to resume training. Loading checks every file against the others and names the
//! file and field that do not fit.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use candle_nn::VarMap;

use crate::atomic::write_atomic;
use crate::config::DiffusionConfig;
use crate::error::{PolicyError, Result};
use crate::init::SeededVarMap;
use crate::model::DiffusionModel;
use crate::normalizer::MinMaxNormalizer;

/// File names of a checkpoint.
pub const CONFIG_FILE: &str = "config.json";
/// The normalisers.
pub const NORMALIZER_FILE: &str = "normalizer.json";
/// The EMA weights.
pub const MODEL_FILE: &str = "model.safetensors";
/// The raw weights for resuming.
pub const STATE_FILE: &str = "train_state.safetensors";
/// The step for resuming.
pub const STATE_JSON: &str = "train_state.json";

/// The normalisers saved with a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalizers {
    /// Of the proprioception.
    pub proprio: MinMaxNormalizer,
    /// Of the actions (in the config's action space).
    pub action: MinMaxNormalizer,
}

/// Progress saved for resuming.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainState {
    /// Optimiser steps done.
    pub step: u64,
    /// Loss of the last step.
    pub loss: f32,
}

/// A loaded policy: its config, normalisers and model with the EMA weights.
pub struct Checkpoint {
    /// The folder it was loaded from.
    pub dir: PathBuf,
    /// The config.
    pub config: DiffusionConfig,
    /// The normalisers.
    pub normalizers: Normalizers,
    /// The model.
    pub model: DiffusionModel,
}

fn file_error(path: &Path, reason: impl Into<String>) -> PolicyError {
    PolicyError::File { path: path.to_owned(), reason: reason.into() }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| file_error(path, e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| file_error(path, e.to_string()))
}

/// The safetensors metadata key holding the CRC-32 of a tensor file's data section.
pub const CHECKSUM_KEY: &str = "m4d.crc32";

/// The data section of a safetensors file (after the 8-byte length and the JSON header).
fn data_section(bytes: &[u8]) -> Option<&[u8]> {
    let header = u64::from_le_bytes(bytes.get(..8)?.try_into().ok()?) as usize;
    bytes.get(8usize.checked_add(header)?..)
}

/// Writes tensors as safetensors through a temporary file and a rename, with the CRC-32 of
/// their data in the header's metadata (so the checksum travels inside the same atomic file).
pub fn save_tensors(path: &Path, tensors: &HashMap<String, Tensor>) -> Result<()> {
    let mut raw: Vec<(&str, Vec<usize>, Vec<u8>)> = Vec::with_capacity(tensors.len());
    for (name, tensor) in tensors {
        let values = tensor
            .to_dtype(candle_core::DType::F32)
            .and_then(|t| t.flatten_all())
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(|e| file_error(path, format!("tensor '{name}': {e}")))?;
        raw.push((name.as_str(), tensor.dims().to_vec(), values.iter().flat_map(|v| v.to_le_bytes()).collect()));
    }
    let serialize = |metadata: Option<HashMap<String, String>>| {
        let views = raw
            .iter()
            .map(|(name, shape, bytes)| {
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), bytes).map(|v| (*name, v))
            })
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| file_error(path, e.to_string()))?;
        safetensors::serialize(views, metadata).map_err(|e| file_error(path, e.to_string()))
    };
    let plain = serialize(None)?;
    let crc = crc32fast::hash(data_section(&plain).expect("safetensors writes its header"));
    let sealed = serialize(Some(HashMap::from([(CHECKSUM_KEY.to_owned(), format!("{crc:08x}"))])))?;
    write_atomic(path, &sealed)
}

/// Checks the CRC-32 in a tensor file's metadata against its data. Files written before
/// checkpoints carried one load with a warning.
fn verify_checksum(path: &Path, bytes: &[u8]) -> Result<()> {
    let (_, metadata) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| file_error(path, e.to_string()))?;
    let stored = metadata.metadata().as_ref().and_then(|m| m.get(CHECKSUM_KEY).cloned());
    let Some(stored) = stored else {
        tracing::warn!("{}: no checksum (written by an older version); loaded unverified", path.display());
        return Ok(());
    };
    let data = data_section(bytes).ok_or_else(|| file_error(path, "truncated header"))?;
    let crc = format!("{:08x}", crc32fast::hash(data));
    if crc != stored {
        return Err(file_error(
            path,
            format!("the tensor data's checksum {crc} differs from the stored {stored}: the file is corrupt"),
        ));
    }
    Ok(())
}

/// Loads tensors into the variables of `varmap`, requiring every variable with its shape,
/// after checking the file's checksum.
pub fn load_into(varmap: &VarMap, path: &Path, device: &Device) -> Result<()> {
    let bytes = std::fs::read(path).map_err(|e| file_error(path, e.to_string()))?;
    verify_checksum(path, &bytes)?;
    let tensors = candle_core::safetensors::load_buffer(&bytes, device).map_err(|e| file_error(path, e.to_string()))?;
    for (name, var) in varmap.data().lock().expect("var map lock").iter() {
        let tensor = tensors.get(name).ok_or_else(|| file_error(path, format!("tensor '{name}' is missing")))?;
        if tensor.shape() != var.shape() {
            return Err(PolicyError::InvalidField {
                path: path.to_owned(),
                field: "tensor shape",
                reason: format!("'{name}' is {:?}, the config builds {:?}", tensor.dims(), var.dims()),
            });
        }
        // an unverified file (one without a checksum) may hold overwritten bytes: weights that
        // are not finite would only turn every action into NaN
        let finite = tensor
            .flatten_all()
            .and_then(|t| t.to_dtype(candle_core::DType::F32))
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(|e| file_error(path, e.to_string()))?
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return Err(file_error(
                path,
                format!("tensor '{name}' holds values that are not finite: the file is corrupt"),
            ));
        }
        var.set(tensor).map_err(|e| file_error(path, e.to_string()))?;
    }
    Ok(())
}

/// Writes a value as pretty JSON, atomically.
fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    write_atomic(path, serde_json::to_string_pretty(value).expect("checkpoint files serialize").as_bytes())
}

/// Writes the config and normalisers of a run.
pub fn save_meta(dir: &Path, config: &DiffusionConfig, normalizers: &Normalizers) -> Result<()> {
    write_json(&dir.join(CONFIG_FILE), config)?;
    write_json(&dir.join(NORMALIZER_FILE), normalizers)
}

/// Reads the config and normalisers of the checkpoint in `dir` (not its weights), each checked
/// against the other.
pub fn load_meta(dir: &Path) -> Result<(DiffusionConfig, Normalizers)> {
    let config_path = dir.join(CONFIG_FILE);
    let config: DiffusionConfig = read_json(&config_path)?;
    config.validate().map_err(|e| file_error(&config_path, e.to_string()))?;
    let normalizer_path = dir.join(NORMALIZER_FILE);
    let normalizers: Normalizers = read_json(&normalizer_path)?;
    for (field, normalizer) in [("proprio", &normalizers.proprio), ("action", &normalizers.action)] {
        normalizer.validate().map_err(|e| PolicyError::InvalidField {
            path: normalizer_path.clone(),
            field,
            reason: e.to_string(),
        })?;
    }
    for (field, got, expected) in [
        ("proprio", normalizers.proprio.dim(), config.proprio_dim),
        ("action", normalizers.action.dim(), config.action_dim()),
    ] {
        if got != expected {
            return Err(PolicyError::InvalidField {
                path: normalizer_path,
                field,
                reason: format!("has {got} dimensions, the config's has {expected}"),
            });
        }
    }
    Ok((config, normalizers))
}

impl Checkpoint {
    /// Loads the checkpoint in `dir` with its EMA weights.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let (config, normalizers) = load_meta(dir)?;
        let varmap = VarMap::new();
        let store = SeededVarMap::new(varmap.clone(), config.seed);
        let model = DiffusionModel::new(&config, store.builder(device))?;
        load_into(&varmap, &dir.join(MODEL_FILE), device)?;
        Ok(Self { dir: dir.to_owned(), config, normalizers, model })
    }
}

/// Reads the training progress of a run, if it has any.
pub fn load_state(dir: &Path) -> Result<Option<TrainState>> {
    let path = dir.join(STATE_JSON);
    if !path.exists() {
        return Ok(None);
    }
    read_json(&path).map(Some)
}

/// Writes the training progress of a run.
pub fn save_state(dir: &Path, state: &TrainState) -> Result<()> {
    write_json(&dir.join(STATE_JSON), state)
}
