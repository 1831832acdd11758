//! Keyboard bindings of teleoperation, robosuite-like, and the command a set of keys gives.
//!
//! Translations are robosuite's (W/S, A/D, R/F). Its rotation keys (Z/X, T/G, C/V) are taken by
//! the MuJoCo viewer (Z light, X side panel, T transparency, C contacts), so rotations are on the
//! arrow keys and `,` / `.`. Keys are named as egui names them ("W", "ArrowUp", "Comma", ...).

use super::command::{GripperToggle, HandInput, TeleopCommand, TeleopEvent, TeleopScale};

/// What a key does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyEffect {
    /// While held: move along (0..3) or turn about (3..6) a base-frame axis, in this direction.
    Twist(usize, i8),
    /// While held: pan the rear camera (+1 left, -1 right).
    Pan(i8),
    /// On press: open a closed gripper, close an open one.
    ToggleGripper,
    /// On press: this event.
    Event(TeleopEvent),
}

/// A key and what it does, with the line `--help` shows for it.
#[derive(Debug, Clone, Copy)]
pub struct KeyBinding {
    /// The key's egui name.
    pub key: &'static str,
    /// Its effect.
    pub effect: KeyEffect,
    /// What it does, in words.
    pub help: &'static str,
}

const fn bind(key: &'static str, effect: KeyEffect, help: &'static str) -> KeyBinding {
    KeyBinding { key, effect, help }
}

/// Every key of keyboard teleoperation (the viewer's own keys stay the viewer's).
pub const KEY_BINDINGS: [KeyBinding; 17] = [
    bind("W", KeyEffect::Twist(0, 1), "move forward (+x of the base)"),
    bind("S", KeyEffect::Twist(0, -1), "move back (-x)"),
    bind("A", KeyEffect::Twist(1, 1), "move left (+y)"),
    bind("D", KeyEffect::Twist(1, -1), "move right (-y)"),
    bind("R", KeyEffect::Twist(2, 1), "move up (+z)"),
    bind("F", KeyEffect::Twist(2, -1), "move down (-z)"),
    bind("ArrowUp", KeyEffect::Twist(4, 1), "pitch down (+ about y)"),
    bind("ArrowDown", KeyEffect::Twist(4, -1), "pitch up (- about y)"),
    bind("ArrowLeft", KeyEffect::Twist(3, -1), "roll left (- about x)"),
    bind("ArrowRight", KeyEffect::Twist(3, 1), "roll right (+ about x)"),
    bind("Comma", KeyEffect::Twist(5, 1), "yaw left (+ about z)"),
    bind("Period", KeyEffect::Twist(5, -1), "yaw right (- about z)"),
    bind("K", KeyEffect::Pan(1), "pan the rear camera left"),
    bind("L", KeyEffect::Pan(-1), "pan the rear camera right"),
    bind("Space", KeyEffect::ToggleGripper, "open / close the gripper"),
    bind("Enter", KeyEffect::Event(TeleopEvent::Save), "end the episode and keep it (with --record)"),
    bind("Delete", KeyEffect::Event(TeleopEvent::Discard), "discard the episode and reset"),
];

/// The bindings as `--help` and the README list them, one key a line.
pub fn bindings_help() -> String {
    let mut lines: Vec<String> = KEY_BINDINGS.iter().map(|b| format!("  {:<10} {}", b.key, b.help)).collect();
    lines.push("  Ctrl+Q     quit (the viewer's key; an unfinished episode is not kept)".into());
    lines.join("\n")
}

/// Turns the keys held and pressed at a step into a command, keeping the gripper's state.
#[derive(Debug, Clone, Default)]
pub struct KeyboardMapper {
    scale: TeleopScale,
    gripper: GripperToggle,
}

impl KeyboardMapper {
    /// A mapper at `scale` (held keys move at its full speeds).
    pub fn new(scale: TeleopScale) -> Self {
        Self { scale, gripper: GripperToggle::default() }
    }

    /// The command of a step in which `held` keys are down and `pressed` keys went down (egui
    /// names; keys without a binding are ignored). The first event pressed wins.
    pub fn command<'a>(
        &mut self,
        held: impl IntoIterator<Item = &'a str>,
        pressed: impl IntoIterator<Item = &'a str>,
    ) -> TeleopCommand {
        self.command_with_hand(held, pressed, &HandInput::default())
    }

    /// [`KeyboardMapper::command`] with a hand-held device's input added: its deflections
    /// (with the dead zone) to the keys' twist, its gripper button to the gripper key, its
    /// event after the keys'.
    pub fn command_with_hand<'a>(
        &mut self,
        held: impl IntoIterator<Item = &'a str>,
        pressed: impl IntoIterator<Item = &'a str>,
        hand: &HandInput,
    ) -> TeleopCommand {
        let effect = |key: &str| KEY_BINDINGS.iter().find(|b| b.key == key).map(|b| b.effect);
        let mut keys = [0.0; 6];
        let mut pan = 0.0;
        for key in held {
            match effect(key) {
                Some(KeyEffect::Twist(axis, sign)) => keys[axis] += f64::from(sign),
                Some(KeyEffect::Pan(sign)) => pan += f64::from(sign),
                _ => {}
            }
        }
        let mut event = None;
        for key in pressed {
            match effect(key) {
                Some(KeyEffect::ToggleGripper) => self.gripper.toggle(),
                Some(KeyEffect::Event(e)) => {
                    event.get_or_insert(e);
                }
                _ => {}
            }
        }
        if hand.toggle_gripper {
            self.gripper.toggle();
        }
        let full = TeleopScale { dead_zone: 0.0, ..self.scale };
        let (from_keys, from_hand) = (full.twist(keys), self.scale.twist(hand.deflection));
        let limits = full.twist([1.0; 6]);
        TeleopCommand {
            twist: std::array::from_fn(|i| (from_keys[i] + from_hand[i]).clamp(-limits[i], limits[i])),
            gripper: self.gripper.opening(),
            cam_pan: pan.clamp(-1.0, 1.0) * self.scale.pan,
            event: event.or(hand.event),
        }
    }

    /// A new episode: the gripper opens.
    pub fn episode_started(&mut self) {
        self.gripper.open();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_keys_move_and_pressed_keys_toggle() {
        let mut keys = KeyboardMapper::new(TeleopScale::default());
        let command = keys.command(["W", "R", "K", "Q"], []);
        assert_eq!(command.twist, [0.15, 0.0, 0.15, 0.0, 0.0, 0.0]);
        assert_eq!((command.gripper, command.cam_pan, command.event), (1.0, 0.5, None));
        // opposite keys cancel
        assert_eq!(keys.command(["A", "D", "Comma"], []).twist, [0.0, 0.0, 0.0, 0.0, 0.0, 0.6]);
        let pressed = keys.command([], ["Space", "Enter", "Delete"]);
        assert_eq!((pressed.gripper, pressed.event), (0.0, Some(TeleopEvent::Save)));
        assert_eq!(keys.command([], []).gripper, 0.0, "the gripper stays closed");
        keys.episode_started();
        assert_eq!(keys.command([], []).gripper, 1.0);
        // a hand-held device adds to the keys, within the speeds
        let hand = HandInput { deflection: [0.05, 1.0, 0.0, 0.0, 0.0, -1.0], toggle_gripper: true, event: None };
        let both = keys.command_with_hand(["A", "Period"], [], &hand);
        assert_eq!(both.twist, [0.0, 0.15, 0.0, 0.0, 0.0, -0.6]);
        assert_eq!(both.gripper, 0.0);
    }

    #[test]
    fn every_binding_is_a_distinct_key_outside_the_viewers_own() {
        let viewer_keys =
            ["Backspace", "OpenBracket", "CloseBracket", "Escape", "C", "E", "H", "I", "J", "M", "T", "U", "X", "Z"];
        for (i, binding) in KEY_BINDINGS.iter().enumerate() {
            assert!(!viewer_keys.contains(&binding.key), "{} is the viewer's", binding.key);
            assert!(KEY_BINDINGS[i + 1..].iter().all(|b| b.key != binding.key), "{} twice", binding.key);
        }
        assert_eq!(bindings_help().lines().count(), KEY_BINDINGS.len() + 1);
    }
}
