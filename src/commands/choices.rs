//! The command line's choices, taken from the types that define them (the task registry, the
//! controller presets, the objects, the placements, the scenes, the visual profiles), so that
//! `--help` lists them and a wrong value is refused with them, without a list kept by hand.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use m4d_controllers::Preset;
use m4d_env::{ObjectKind, Placement, SceneId, TaskId, VisualProfile};

/// A parser that accepts the names of `all` (as `name` spells them) and gives the item named:
/// the value is parsed once, here at the edge, and the commands hold the type.
fn named<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(all.iter().map(|&item| name(item))).try_map(move |chosen: String| {
        // clap has checked `chosen` against the same names
        all.iter().copied().find(|&item| name(item) == chosen).ok_or_else(|| format!("no choice named {chosen:?}"))
    })
}

/// The registered tasks.
pub fn tasks() -> impl TypedValueParser<Value = TaskId> {
    named(TaskId::ALL, TaskId::name)
}

/// The controller presets that execute `ee_goal` actions.
pub fn controllers() -> impl TypedValueParser<Value = Preset> {
    named(&Preset::ALL, Preset::name)
}

/// The objects.
pub fn objects() -> impl TypedValueParser<Value = ObjectKind> {
    named(&ObjectKind::ALL, ObjectKind::name)
}

/// The goal placements.
pub fn placements() -> impl TypedValueParser<Value = Placement> {
    named(&Placement::ALL, Placement::name)
}

/// The scenes.
pub fn scenes() -> impl TypedValueParser<Value = SceneId> {
    named(&SceneId::ALL, SceneId::name)
}

/// The visual profiles.
pub fn profiles() -> impl TypedValueParser<Value = VisualProfile> {
    named(&VisualProfile::ALL, VisualProfile::name)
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
        for &task in m4d_env::TaskId::ALL {
            let chosen = parser.parse_ref(&command, None, std::ffi::OsStr::new(task.name())).unwrap();
            assert_eq!(chosen, task);
        }
    }
}
