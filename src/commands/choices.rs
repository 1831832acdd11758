//! The command line's choices, taken from the types that define them (the task registry, the
//! controller presets, the objects, the placements, the scenes, the visual profiles), so that
//! `--help` lists them and a wrong value is refused with them, without a list kept by hand.

use clap::builder::PossibleValuesParser;
use m4d_controllers::Preset;
use m4d_env::{ObjectKind, Placement, SceneId, TaskId, VisualProfile};

/// A parser that accepts the names of `all` (as `name` spells them).
fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> PossibleValuesParser {
    PossibleValuesParser::new(all.iter().map(|&item| name(item)))
}

/// The registered tasks.
pub fn tasks() -> PossibleValuesParser {
    names(TaskId::ALL, TaskId::name)
}

/// The controller presets that execute `ee_goal` actions.
pub fn controllers() -> PossibleValuesParser {
    names(&Preset::ALL, Preset::name)
}

/// The objects.
pub fn objects() -> PossibleValuesParser {
    names(&ObjectKind::ALL, ObjectKind::name)
}

/// The goal placements.
pub fn placements() -> PossibleValuesParser {
    names(&Placement::ALL, Placement::name)
}

/// The scenes.
pub fn scenes() -> PossibleValuesParser {
    names(&SceneId::ALL, SceneId::name)
}

/// The visual profiles.
pub fn profiles() -> PossibleValuesParser {
    names(&VisualProfile::ALL, VisualProfile::name)
}

#[cfg(test)]
mod tests {
    use clap::builder::TypedValueParser;

    #[test]
    fn every_registered_task_is_a_choice_and_others_are_refused() {
        let parser = super::tasks();
        let values: Vec<String> = parser.possible_values().unwrap().map(|value| value.get_name().to_owned()).collect();
        let registered: Vec<&str> = m4d_env::TaskId::ALL.iter().map(|task| task.name()).collect();
        assert_eq!(values, registered);
        let command = clap::Command::new("m4d");
        let refused = parser.parse_ref(&command, None, std::ffi::OsStr::new("pick-place-hard")).unwrap_err();
        assert!(refused.to_string().contains("pick-place-easy"), "{refused}");
    }
}
