//! The scripted device: a text file of commands, one env step a line, that drives a session
//! without a window (tests, and the replay of a recorded teleoperation, which a recording
//! writes in this form).
//!
//! A line holds eight numbers separated by spaces: the base-frame TCP twist `vx vy vz wx wy wz`
//! (m/s, rad/s), the gripper opening (0..1) and the rear camera's pan rate (rad/s); or one of
//! the words `save` and `discard`, which end the episode as the keyboard's Enter and Delete do
//! (and take no env step). Blank lines and text after `#` are ignored. The numbers are written
//! in their shortest exact form, so a replay reproduces a recording bit for bit.

use std::path::Path;

use super::command::{TeleopCommand, TeleopEvent};
use crate::error::{AgentError, Result};

/// The name of the values of a command line, in order.
const FIELDS: [&str; 8] = ["vx", "vy", "vz", "wx", "wy", "wz", "gripper", "cam_pan"];

/// The largest script read (64 MiB: a million command lines, hours of teleoperation at 10 Hz).
const MAX_SCRIPT_BYTES: u64 = 64 << 20;

/// Commands read from a script file, in order.
#[derive(Debug, Clone)]
pub struct ScriptDevice {
    commands: std::vec::IntoIter<TeleopCommand>,
}

impl ScriptDevice {
    /// Reads and checks the whole script (an error names the file, the line and the value).
    pub fn open(path: &Path) -> Result<Self> {
        use std::io::Read;
        // read at most one byte past the cap, so that a stream without an end (/dev/zero)
        // is refused instead of filling the memory
        let file = std::fs::File::open(path).map_err(AgentError::io(path))?;
        let mut bytes = Vec::new();
        file.take(MAX_SCRIPT_BYTES + 1).read_to_end(&mut bytes).map_err(AgentError::io(path))?;
        if bytes.len() as u64 > MAX_SCRIPT_BYTES {
            return Err(AgentError::InvalidOption {
                option: "--device",
                value: format!("script:{}", path.display()),
                expected: format!(
                    "a script of at most {} MiB (an episode of commands is far less)",
                    MAX_SCRIPT_BYTES >> 20
                ),
            });
        }
        let text = String::from_utf8(bytes).map_err(|e| AgentError::InvalidOption {
            option: "--device",
            value: format!("script:{}", path.display()),
            expected: format!("a text file of command lines; byte {} is not UTF-8", e.utf8_error().valid_up_to()),
        })?;
        let commands = parse(&text).map_err(|(line, problem)| AgentError::InvalidOption {
            option: "--device",
            value: format!("script:{}", path.display()),
            expected: format!("line {line}: {problem}"),
        })?;
        Ok(Self { commands: commands.into_iter() })
    }
}

impl Iterator for ScriptDevice {
    type Item = TeleopCommand;

    fn next(&mut self) -> Option<TeleopCommand> {
        self.commands.next()
    }
}

/// Parses a script's text; an error is (1-based line, problem).
pub fn parse(text: &str) -> std::result::Result<Vec<TeleopCommand>, (usize, String)> {
    let mut commands = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or_default().trim();
        let event = match line {
            "" => continue,
            "save" => Some(TeleopEvent::Save),
            "discard" => Some(TeleopEvent::Discard),
            _ => None,
        };
        if let Some(event) = event {
            commands.push(TeleopCommand { event: Some(event), ..TeleopCommand::idle(1.0) });
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.len() != FIELDS.len() {
            return Err((
                index + 1,
                format!(
                    "{} values, expected {} ({}) or 'save' / 'discard'",
                    words.len(),
                    FIELDS.len(),
                    FIELDS.join(" ")
                ),
            ));
        }
        let mut values = [0.0; 8];
        for (k, word) in words.iter().enumerate() {
            values[k] = word
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| (index + 1, format!("{} is '{word}', not a finite number", FIELDS[k])))?;
        }
        if !(0.0..=1.0).contains(&values[6]) {
            return Err((index + 1, format!("gripper is {}, expected 0 (closed) to 1 (open)", values[6])));
        }
        commands.push(TeleopCommand {
            twist: values[..6].try_into().expect("six values"),
            gripper: values[6],
            cam_pan: values[7],
            event: None,
        });
    }
    Ok(commands)
}

/// The script lines of one executed step's command (its motion, then its event if any).
pub fn script_lines(command: &TeleopCommand) -> Vec<String> {
    let mut lines = Vec::with_capacity(2);
    let [vx, vy, vz, wx, wy, wz] = command.twist;
    lines.push(format!("{vx} {vy} {vz} {wx} {wy} {wz} {} {}", command.gripper, command.cam_pan));
    match command.event {
        Some(TeleopEvent::Save) => lines.push("save".into()),
        Some(TeleopEvent::Discard) => lines.push("discard".into()),
        None => {}
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_exactly() {
        let command = TeleopCommand {
            twist: [0.1, -1.0 / 3.0, 0.0, 1e-17, -0.6, 2.0],
            gripper: 0.25,
            cam_pan: -0.5,
            event: Some(TeleopEvent::Save),
        };
        let text = script_lines(&command).join("\n") + "\n# a comment\n\n";
        let parsed = parse(&text).unwrap();
        assert_eq!(parsed.len(), 2);
        assert_eq!(parsed[0], TeleopCommand { event: None, ..command });
        assert_eq!(parsed[1].event, Some(TeleopEvent::Save));
    }

    #[test]
    fn bad_lines_name_the_line_and_the_value() {
        assert_eq!(parse("0 0 0 0 0 0 1 0\n0 0 0\n").unwrap_err().0, 2);
        let (line, problem) = parse("0 0 0 0 0 0 1 0 # ok\n0 0 x 0 0 0 1 0").unwrap_err();
        assert_eq!(line, 2);
        assert!(problem.contains("vz is 'x'"), "{problem}");
        assert!(parse("0 0 0 0 0 0 1.5 0").unwrap_err().1.contains("gripper is 1.5"));
        assert!(parse("0 0 0 0 0 0 1 NaN").unwrap_err().1.contains("cam_pan"));
    }
}
