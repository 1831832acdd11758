//! Demonstration datasets: episode files round-trip, corrupt and truncated files are named,
//! a non-empty folder is refused without resume, and resume reconciles what a killed run left.

use m4d_policy::dataset::{
    DatasetSpec, DatasetWriter, EpisodeData, EpisodeMeta, INDEX_FILE, episode_file_name, load_episodes, validate,
};

fn spec() -> DatasetSpec {
    DatasetSpec {
        task: "reach-easy".into(),
        object: "banana".into(),
        placement: "nominal".into(),
        agent: "expert".into(),
        controller: "rem-qp".into(),
        cameras: vec!["wrist".into(), "front".into(), "rear".into()],
        image_size: [64, 64],
        env_dt: 0.1,
        goal_noise: 0.0,
        driver: None,
        joint_velocity_relabelled: false,
        cloud_points: 0,
    }
}

/// A short synthetic episode: images and proprioception that vary with the step and seed.
fn episode(seed: u64, steps: usize) -> EpisodeData {
    let meta = EpisodeMeta { success: seed.is_multiple_of(2), ..spec().episode_meta(seed) };
    let mut data = EpisodeData::new(meta);
    let pixels = 64 * 64 * 3;
    for k in 0..steps {
        let images: Vec<Vec<u8>> = (0..3).map(|c| vec![(seed as usize * 31 + k * 7 + c) as u8; pixels]).collect();
        let rgb: Vec<&[u8]> = images.iter().map(Vec::as_slice).collect();
        let proprio: Vec<f64> = (0..19).map(|i| (i + k) as f64 * 0.1 + seed as f64).collect();
        let ee_goal = [0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let joint = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        data.push(&rgb, &proprio, &ee_goal, &joint, if k < 2 { "navigate" } else { "place" }).unwrap();
    }
    data
}

#[test]
fn datasets_round_trip_validate_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = DatasetWriter::open(dir.path(), spec(), false).unwrap();
    let first = episode(0, 4);
    writer.add(&first).unwrap();
    writer.add(&episode(1, 3)).unwrap();
    assert!(writer.add(&episode(1, 3)).unwrap_err().to_string().contains("already"));
    // a step of the wrong shape is refused, naming what is wrong
    let mut short = episode(9, 0);
    let error = short.push(&[&[0u8; 10]], &[0.0; 19], &[0.0; 9], &[0.0; 12], "x").unwrap_err().to_string();
    assert!(error.contains("camera images") || error.contains("image bytes"), "{error}");

    // round trip, bit for bit
    let read = EpisodeData::read(&dir.path().join(episode_file_name(0))).unwrap();
    assert_eq!(read, first);
    assert_eq!(read.meta.phases, ["navigate", "place"]);
    let summary = validate(dir.path()).unwrap();
    assert_eq!((summary.episodes, summary.successes, summary.steps), (2, 1, 7));
    assert!(summary.invalid.is_empty());
    assert_eq!(summary.phase_steps["place"], 3);

    // a non-empty folder is refused without resume; another spec is refused with it (once this
    // writer has let its lock go)
    drop(writer);
    let error = DatasetWriter::open(dir.path(), spec(), false).unwrap_err().to_string();
    assert!(error.contains("not empty") && error.contains("--resume"), "{error}");
    let other = DatasetSpec { task: "pick-place-easy".into(), ..spec() };
    assert!(DatasetWriter::open(dir.path(), other, true).is_err());

    // a killed run: episode 2 written but not indexed, a temporary file left behind
    std::fs::write(dir.path().join(episode_file_name(2)), episode(2, 2).to_bytes().unwrap()).unwrap();
    std::fs::write(dir.path().join(".episode_000003.safetensors.tmp99"), b"partial").unwrap();
    let resumed = DatasetWriter::open(dir.path(), spec(), true).unwrap();
    let seeds: Vec<u64> = resumed.index().episodes.iter().map(|e| e.seed).collect();
    assert_eq!(seeds, [0, 1, 2]);
    assert!(!dir.path().join(".episode_000003.safetensors.tmp99").exists());
    assert!(validate(dir.path()).unwrap().invalid.is_empty());

    // a truncated file and a flipped byte are both reported by name
    let path1 = dir.path().join(episode_file_name(1));
    let bytes = std::fs::read(&path1).unwrap();
    std::fs::write(&path1, &bytes[..bytes.len() / 2]).unwrap();
    let path2 = dir.path().join(episode_file_name(2));
    let mut bytes2 = std::fs::read(&path2).unwrap();
    let last = bytes2.len() - 10;
    bytes2[last] ^= 0xff;
    std::fs::write(&path2, &bytes2).unwrap();
    let summary = validate(dir.path()).unwrap();
    let bad: Vec<&str> = summary.invalid.iter().map(|(f, _)| f.as_str()).collect();
    assert_eq!(bad, [episode_file_name(1), episode_file_name(2)]);
    assert!(summary.invalid.iter().all(|(_, reason)| reason.contains("checksum")), "{:?}", summary.invalid);
    let error = load_episodes(dir.path()).unwrap_err().to_string();
    assert!(error.contains(&episode_file_name(1)), "{error}");
    // the structural check catches a truncated file even without the index
    let error = EpisodeData::read(&path1).unwrap_err().to_string();
    assert!(error.contains(&episode_file_name(1)) && error.contains("safetensors"), "{error}");
    // a broken index is named too
    std::fs::write(dir.path().join(INDEX_FILE), "{ not json").unwrap();
    assert!(validate(dir.path()).unwrap_err().to_string().contains(INDEX_FILE));
}

/// The dataset in `dir` with its index edited by `edit` (on the parsed JSON).
fn edit_index(dir: &std::path::Path, edit: impl Fn(&mut serde_json::Value)) {
    let path = dir.join(INDEX_FILE);
    let mut index: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    edit(&mut index);
    std::fs::write(&path, serde_json::to_vec_pretty(&index).unwrap()).unwrap();
}

#[test]
fn an_index_is_trusted_only_as_far_as_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = DatasetWriter::open(dir.path(), spec(), false).unwrap();
    for seed in 0..3 {
        writer.add(&episode(seed, 3)).unwrap();
    }
    let pristine = std::fs::read(dir.path().join(INDEX_FILE)).unwrap();
    let restore = || std::fs::write(dir.path().join(INDEX_FILE), &pristine).unwrap();
    // a duplicated entry: "4 episodes" from 3
    edit_index(dir.path(), |index| {
        let first = index["episodes"][0].clone();
        index["episodes"].as_array_mut().unwrap().push(first);
    });
    let error = validate(dir.path()).unwrap_err().to_string();
    assert!(error.contains("listed twice") && error.contains("episodes[3]"), "{error}");
    assert!(load_episodes(dir.path()).is_err());
    // paths out of the dataset folder
    for file in ["../../x.safetensors", "/tmp/x.safetensors", "sub/episode_000000.safetensors"] {
        restore();
        edit_index(dir.path(), |index| index["episodes"][0]["file"] = file.into());
        let error = validate(dir.path()).unwrap_err().to_string();
        assert!(error.contains("episodes[0].file") && error.contains(file), "{error}");
    }
    restore();
    // resuming over a corrupt indexed file sets it aside and collects that seed again
    let victim = dir.path().join(episode_file_name(1));
    let mut bytes = std::fs::read(&victim).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0xff;
    std::fs::write(&victim, &bytes).unwrap();
    drop(writer);
    let writer = DatasetWriter::open(dir.path(), spec(), true).unwrap();
    assert!(!writer.has(1) && writer.has(0) && writer.has(2));
    assert!(dir.path().join(format!("{}.corrupt", episode_file_name(1))).exists(), "kept for inspection");
    assert_eq!(validate(dir.path()).unwrap().episodes, 2);
}

#[test]
fn a_non_finite_value_in_an_episode_names_its_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let mut data = episode(0, 2);
    data.proprio[19 + 4] = f32::NAN;
    let bytes = data.to_bytes().unwrap();
    let path = dir.path().join("bad.safetensors");
    std::fs::write(&path, bytes).unwrap();
    let error = EpisodeData::read(&path).unwrap_err().to_string();
    assert!(error.contains("'proprio'") && error.contains("step 1") && error.contains("column 4"), "{error}");
}
