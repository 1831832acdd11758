//! The 3Dconnexion SpaceMouse over HID (hidapi): six axes and two buttons.
//!
//! Reports (Linux hidraw): id 1 carries the translation (x, y, z as little-endian i16; newer
//! devices append the rotation in the same report), id 2 the rotation, id 3 the buttons.
//! Values are divided by 350 and clipped to [-1, 1] (robosuite's scaling). The device frame
//! (x right, y towards the user, z down) is turned into the base frame (x forward, y left, z
//! up) for a user behind the robot. The left button toggles the gripper, the right one
//! discards the episode.

use hidapi::{HidApi, HidDevice};

use super::command::{HandInput, TeleopEvent};
use crate::error::{AgentError, Result};

/// 3Dconnexion's own USB vendor id: every product of it is a 3D mouse.
const VENDOR_3DCONNEXION: u16 = 0x256f;
/// Logitech's vendor id, under which the older 3Dconnexion devices were sold.
const VENDOR_LOGITECH: u16 = 0x046d;
/// The 3D mice among Logitech's product ids (SpaceNavigator, SpaceExplorer, SpaceMouse Plus /
/// Pro / Wireless / Compact, the universal receiver).
const LOGITECH_3D_MICE: [u16; 9] = [0xc603, 0xc605, 0xc606, 0xc621, 0xc623, 0xc625, 0xc626, 0xc627, 0xc62b];
/// Raw value of full deflection.
const FULL_SCALE: f64 = 350.0;

/// An open SpaceMouse.
pub struct SpaceMouse {
    device: HidDevice,
    name: String,
    /// Device-frame translation and rotation, scaled to [-1, 1].
    raw: [f64; 6],
    buttons: u8,
}

/// The error for a missing or unreadable device.
fn not_available(problem: String) -> AgentError {
    AgentError::InvalidOption { option: "--device", value: "spacemouse".into(), expected: problem }
}

impl SpaceMouse {
    /// Opens the first SpaceMouse plugged in (an error when there is none, or when it cannot
    /// be opened, e.g. without read access to its /dev/hidraw node).
    pub fn open() -> Result<Self> {
        let api = HidApi::new().map_err(|e| not_available(format!("HID is not available: {e}")))?;
        let info = api
            .device_list()
            .find(|d| {
                d.vendor_id() == VENDOR_3DCONNEXION
                    || (d.vendor_id() == VENDOR_LOGITECH && LOGITECH_3D_MICE.contains(&d.product_id()))
            })
            .ok_or_else(|| {
                not_available("no 3Dconnexion SpaceMouse is plugged in (none among the HID devices)".into())
            })?;
        let name = info.product_string().unwrap_or("SpaceMouse").to_owned();
        let device = info.open_device(&api).map_err(|e| {
            not_available(format!("{name} found but not opened ({e}); check read access to its /dev/hidraw node"))
        })?;
        device.set_blocking_mode(false).map_err(|e| not_available(format!("{name}: {e}")))?;
        Ok(Self { device, name, raw: [0.0; 6], buttons: 0 })
    }

    /// The device's product name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Reads every report waiting and returns the state: deflections in the base frame, and
    /// the button presses since the last poll.
    pub fn poll(&mut self) -> Result<HandInput> {
        let mut input = HandInput::default();
        let mut report = [0u8; 64];
        loop {
            let n =
                self.device.read(&mut report).map_err(|e| not_available(format!("{}: read failed: {e}", self.name)))?;
            if n == 0 {
                break;
            }
            let pressed = apply_report(&mut self.raw, &mut self.buttons, &report[..n]);
            if pressed & 1 != 0 {
                input.toggle_gripper = true;
            }
            if pressed & 2 != 0 {
                input.event = Some(TeleopEvent::Discard);
            }
        }
        input.deflection = to_base_frame(self.raw);
        Ok(input)
    }
}

/// Applies one HID report to the device state; returns the buttons newly pressed (bit 0 left,
/// bit 1 right).
fn apply_report(raw: &mut [f64; 6], buttons: &mut u8, report: &[u8]) -> u8 {
    let axes = |bytes: &[u8]| -> [f64; 3] {
        std::array::from_fn(|k| {
            (f64::from(i16::from_le_bytes([bytes[2 * k], bytes[2 * k + 1]])) / FULL_SCALE).clamp(-1.0, 1.0)
        })
    };
    match report {
        [1, rest @ ..] if rest.len() >= 12 => {
            raw[..3].copy_from_slice(&axes(&rest[..6]));
            raw[3..].copy_from_slice(&axes(&rest[6..12]));
        }
        [1, rest @ ..] if rest.len() >= 6 => raw[..3].copy_from_slice(&axes(&rest[..6])),
        [2, rest @ ..] if rest.len() >= 6 => raw[3..].copy_from_slice(&axes(&rest[..6])),
        [3, state, ..] => {
            let pressed = state & !*buttons;
            *buttons = *state;
            return pressed;
        }
        _ => {}
    }
    0
}

/// Device frame (x right, y towards the user, z down) to base frame (x forward, y left, z up),
/// the same proper rotation for both halves.
fn to_base_frame(raw: [f64; 6]) -> [f64; 6] {
    [-raw[1], -raw[0], -raw[2], -raw[4], -raw[3], -raw[5]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_update_axes_and_buttons() {
        let (mut raw, mut buttons) = ([0.0; 6], 0u8);
        // push away from the user (y = -350) and lift (z = -175)
        let mut report = vec![1u8];
        for v in [0i16, -350, -175] {
            report.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(apply_report(&mut raw, &mut buttons, &report), 0);
        let base = to_base_frame(raw);
        assert_eq!(&base[..3], &[1.0, -0.0, 0.5]);
        // rotation report, a value past full scale is clipped
        let mut report = vec![2u8];
        for v in [0i16, 0, 700] {
            report.extend_from_slice(&v.to_le_bytes());
        }
        apply_report(&mut raw, &mut buttons, &report);
        assert_eq!(to_base_frame(raw)[5], -1.0);
        assert_eq!(apply_report(&mut raw, &mut buttons, &[3, 1]), 1, "left pressed");
        assert_eq!(apply_report(&mut raw, &mut buttons, &[3, 3]), 2, "right pressed, left still held");
        assert_eq!(apply_report(&mut raw, &mut buttons, &[3, 0]), 0);
    }
}
