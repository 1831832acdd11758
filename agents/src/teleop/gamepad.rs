//! A gamepad (gilrs): sticks and triggers move the TCP, buttons work the gripper and episodes.
//!
//! Left stick: forward/back and left/right; triggers: up (right) and down (left); right stick:
//! roll (left/right) and pitch (up/down); shoulder buttons: yaw left (left) and right (right);
//! South (A / cross): toggle the gripper; Start: keep the episode; Select: discard it.

use gilrs::{Axis, Button, EventType, GamepadId, Gilrs};

use super::command::{HandInput, TeleopEvent};
use crate::error::{AgentError, Result};

/// The first gamepad connected.
pub struct Gamepad {
    gilrs: Gilrs,
    id: GamepadId,
    name: String,
}

fn not_available(problem: String) -> AgentError {
    AgentError::InvalidOption { option: "--device", value: "gamepad".into(), expected: problem }
}

impl Gamepad {
    /// Opens the first gamepad connected (an error when there is none).
    pub fn open() -> Result<Self> {
        let gilrs = Gilrs::new().map_err(|e| not_available(format!("gamepads are not available: {e}")))?;
        let (id, name) = gilrs
            .gamepads()
            .find(|(_, pad)| pad.is_connected())
            .map(|(id, pad)| (id, pad.name().to_owned()))
            .ok_or_else(|| not_available("no gamepad is connected".into()))?;
        Ok(Self { gilrs, id, name })
    }

    /// The gamepad's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Takes the events since the last poll and returns the sticks' state and the presses.
    pub fn poll(&mut self) -> Result<HandInput> {
        let mut input = HandInput::default();
        while let Some(event) = self.gilrs.next_event() {
            if event.id != self.id {
                continue;
            }
            match event.event {
                EventType::ButtonPressed(Button::South, _) => input.toggle_gripper = true,
                EventType::ButtonPressed(Button::Start, _) => input.event = Some(TeleopEvent::Save),
                EventType::ButtonPressed(Button::Select, _) => input.event = Some(TeleopEvent::Discard),
                EventType::Disconnected => return Err(not_available(format!("{} was disconnected", self.name))),
                _ => {}
            }
        }
        let pad = self.gilrs.gamepad(self.id);
        let axis = |a: Axis| f64::from(pad.value(a));
        let trigger = |b: Button| pad.button_data(b).map_or(0.0, |d| f64::from(d.value()));
        let held = |b: Button| if pad.is_pressed(b) { 1.0 } else { 0.0 };
        input.deflection = [
            axis(Axis::LeftStickY),
            -axis(Axis::LeftStickX),
            trigger(Button::RightTrigger2) - trigger(Button::LeftTrigger2),
            axis(Axis::RightStickX),
            -axis(Axis::RightStickY),
            held(Button::LeftTrigger) - held(Button::RightTrigger),
        ];
        Ok(input)
    }
}
