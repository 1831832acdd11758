//! The task registry is the one place that knows the tasks: no code outside the task module
//! (`env/src/task/`) decides anything by matching on a task's id. A task's own values (its
//! goal, where the object is picked up, how the base approaches) are read from its
//! `Mission`, so a new task needs no change elsewhere.

use std::path::{Path, PathBuf};

/// The workspace's Rust sources outside the task module and outside `vendor/` and `target/`.
fn sources(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            let skipped = ["target", "vendor", ".git", ".venv", "node_modules"].contains(&name.as_str())
                || path.ends_with("env/src/task");
            if !skipped {
                sources(&path, found);
            }
        } else if name.ends_with(".rs") {
            found.push(path);
        }
    }
}

/// Whether `code` (one line without its comment) decides by a task id: a match arm on a
/// variant, a comparison with one, or `matches!` against one.
fn decides_by_task_id(code: &str) -> bool {
    let compared = ["== TaskId::", "!= TaskId::", "== m4d_env::TaskId::", "!= m4d_env::TaskId::"];
    if compared.iter().any(|pattern| code.contains(pattern))
        || (code.contains("matches!(") && code.contains("TaskId::"))
    {
        return true;
    }
    code.match_indices("TaskId::").any(|(at, _)| {
        let rest = &code[at + "TaskId::".len()..];
        let variant: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        let after = rest[variant.len()..].trim_start();
        variant.starts_with(|c: char| c.is_ascii_uppercase())
            && variant != "ALL"
            && (after.starts_with("=>") || after.starts_with('|'))
    })
}

#[test]
fn no_code_outside_the_task_module_matches_on_a_task_id() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    sources(root, &mut files);
    assert!(files.len() > 50, "found only {} sources under {}", files.len(), root.display());
    let mut offenders = Vec::new();
    for file in &files {
        if file.ends_with("tests/task_registry.rs") {
            continue;
        }
        for (number, line) in std::fs::read_to_string(file).unwrap().lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if decides_by_task_id(code) {
                offenders.push(format!(
                    "{}:{}: {}",
                    file.strip_prefix(root).unwrap().display(),
                    number + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(offenders.is_empty(), "code outside env/src/task/ decides by a task id:\n{}", offenders.join("\n"));
}

#[test]
fn the_check_finds_each_way_of_deciding_by_a_task_id() {
    for code in [
        "            TaskId::ReachEasy => \"container\",",
        "        TaskId::WbcTwoTable | TaskId::PickPlaceEasy => {",
        "    let lift = if self.task == TaskId::PickPlaceKitchen { 0.0 } else { 0.05 };",
        "    Target::Goal => self.task != TaskId::OpenDoorKitchen,",
        "    if matches!(task, TaskId::ReachKitchen) {",
    ] {
        assert!(decides_by_task_id(code), "{code}");
    }
    for code in
        ["    for &task in TaskId::ALL {", "    let task = TaskId::parse(name)?;", "    layout(TaskId::WbcTwoTable)"]
    {
        assert!(!decides_by_task_id(code), "{code}");
    }
}
