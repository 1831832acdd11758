//! The learning pipeline end to end on a tiny scale: demonstrations from `m4d collect`, a
//! policy from `m4d train` (refusing data that does not fit and runs it would overwrite,
//! resuming), and `m4d eval` running the checkpoint as an agent.

use std::process::{Command, Output};

fn m4d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).output().expect("run m4d")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

const TINY: &str = r#"{"network": "unet", "action_space": "joint_velocity", "views": ["wrist"], "image_size": 32,
 "crop_size": 28, "horizon": 8, "obs_steps": 2, "action_steps": 4, "width": 32, "denoiser_layers": 2, "heads": 4,
 "encoder_channels": [8, 16], "groups": 4, "diffusion_steps": 20, "inference_steps": 5, "train_steps": 20,
 "warmup_steps": 5, "batch_size": 8}"#;

#[test]
fn collect_train_resume_and_evaluate_a_policy() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let collected =
        m4d(&["collect", "--task", "reach-easy", "--episodes", "2", "--size", "32", "--out", &path("data")]);
    assert!(collected.status.success(), "{}", text(&collected));
    std::fs::write(path("tiny.json"), TINY).unwrap();
    // `m4d train` of the tiny config on the collected data into `run`, with `extra` flags
    let train = |run: &str, extra: &[&str]| {
        let (config, data, out) = (path("tiny.json"), path("data"), path(run));
        m4d(&[&["train", "--config", &config, "--data", &data, "--out", &out][..], extra].concat())
    };

    // a config whose view or image size the dataset lacks is refused before training
    let other = TINY.replace(r#""views": ["wrist"]"#, r#""views": ["ceiling"]"#);
    std::fs::write(path("other.json"), other).unwrap();
    let refused = m4d(&["train", "--config", &path("other.json"), "--data", &path("data"), "--out", &path("bad")]);
    assert!(!refused.status.success() && text(&refused).contains("ceiling"), "{}", text(&refused));
    assert!(!dir.path().join("bad").join("model.safetensors").exists());

    let trained = train("run", &["--eval-every", "10", "--eval-trials", "1"]);
    assert!(trained.status.success(), "{}", text(&trained));
    assert!(text(&trained).contains("samples/s") && text(&trained).contains("replay error"), "{}", text(&trained));
    for file in ["model.safetensors", "config.json", "normalizer.json", "train_state.json", "evals.jsonl"] {
        assert!(dir.path().join("run").join(file).is_file(), "{file}");
    }
    // periodic rollouts through the sweep machinery: at step 10 and at the end
    let evals: Vec<serde_json::Value> = std::fs::read_to_string(path("run/evals.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(evals.iter().map(|e| e["step"].as_u64().unwrap()).collect::<Vec<_>>(), [10, 20]);
    assert!(evals.iter().all(|e| e["task"] == "reach-easy" && e["trials"] == 1));
    // each point of the curve has its replay error and a copy of its checkpoint
    assert!(evals.iter().all(|e| e["replay_error"].as_f64().is_some_and(|r| r.is_finite() && r > 0.0)), "{evals:?}");
    assert!(dir.path().join("run/snapshots/step-10/model.safetensors").is_file());
    assert!(dir.path().join("run/evals/step-20-reach-easy/results.jsonl").is_file());
    let again = train("run", &[]);
    assert!(!again.status.success() && text(&again).contains("--resume"), "{}", text(&again));
    // a longer budget is another recipe (the learning-rate schedule stretches with it)
    let mismatched = train("run", &["--train-steps", "30", "--resume"]);
    assert!(!mismatched.status.success() && text(&mismatched).contains("another config"), "{}", text(&mismatched));
    assert!(text(&mismatched).contains("train_steps: 20 -> 30"), "{}", text(&mismatched));
    let zero = train("zero", &["--train-steps", "0"]);
    assert!(!zero.status.success() && text(&zero).contains("train_steps"), "{}", text(&zero));
    // a finished run resumed trains nothing and rewrites nothing
    let state_before = std::fs::read(path("run/train_state.json")).unwrap();
    let resumed = train("run", &["--resume"]);
    assert!(resumed.status.success() && text(&resumed).contains("nothing to train"), "{}", text(&resumed));
    assert_eq!(std::fs::read(path("run/train_state.json")).unwrap(), state_before);
    let behind = train("run", &["--resume", "--stop-at", "12"]);
    assert!(!behind.status.success() && text(&behind).contains("already at step 20"), "{}", text(&behind));

    // a run stopped part-way through its schedule, then carried on to its end
    let step_of = |run: &str| -> u64 {
        let state: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(run).join("train_state.json")).unwrap()).unwrap();
        state["step"].as_u64().unwrap()
    };
    let past = train("part", &["--stop-at", "21"]);
    assert!(!past.status.success() && text(&past).contains("--stop-at 21"), "{}", text(&past));
    let stopped = train("part", &["--stop-at", "12"]);
    assert!(stopped.status.success() && text(&stopped).contains("12 steps"), "{}", text(&stopped));
    assert_eq!(step_of("part"), 12);
    let finished = train("part", &["--resume"]);
    assert!(finished.status.success() && text(&finished).contains("8 steps"), "{}", text(&finished));
    assert_eq!(step_of("part"), 20);

    // fine-tuning from the run: another schedule, the run's normalisers; another model is refused
    let gentle = TINY.replace(r#""train_steps": 20"#, r#""train_steps": 6, "learning_rate": 0.0001"#);
    std::fs::write(path("gentle.json"), gentle).unwrap();
    let init = ["--init", &path("run")];
    let tuned = m4d(&[
        &["train", "--config", &path("gentle.json"), "--data", &path("data"), "--out", &path("tuned")][..],
        &init,
    ]
    .concat());
    assert!(tuned.status.success() && text(&tuned).contains("6 steps"), "{}", text(&tuned));
    assert_eq!(
        std::fs::read(path("tuned/normalizer.json")).unwrap(),
        std::fs::read(path("run/normalizer.json")).unwrap()
    );
    let wider = TINY.replace(r#""width": 32"#, r#""width": 16"#);
    std::fs::write(path("wider.json"), wider).unwrap();
    let refused =
        m4d(&[&["train", "--config", &path("wider.json"), "--data", &path("data"), "--out", &path("wide")][..], &init]
            .concat());
    assert!(!refused.status.success() && text(&refused).contains("only the training schedule"), "{}", text(&refused));
    assert!(!dir.path().join("wide").exists(), "a refused fine-tuning writes nothing");

    // the checkpoint runs as an agent of a sweep (rendering its camera at its image size)
    let evaluated =
        m4d(&["eval", "--agents", &path("run"), "--tasks", "reach-easy", "--trials", "1", "--out", &path("eval")]);
    assert!(evaluated.status.success(), "{}", text(&evaluated));
    let results: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(path("eval/results.json")).unwrap()).unwrap();
    assert_eq!(results.len(), 1);
    assert_eq!(results[0]["agent"], path("run"));
    assert!(results[0]["steps"].as_u64().unwrap() > 0);

    // a truncated checkpoint is named
    let model = dir.path().join("run").join("model.safetensors");
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() / 3]).unwrap();
    let broken =
        m4d(&["eval", "--agents", &path("run"), "--tasks", "reach-easy", "--trials", "1", "--out", &path("eval2")]);
    assert!(!broken.status.success() && text(&broken).contains("model.safetensors"), "{}", text(&broken));
}
