//! What a teleoperation device asks for at one env step, and the scaling every device shares.

use crate::error::{AgentError, Result};

/// How a person ends an episode from a device (the session ends when the window closes or the
/// script runs out).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TeleopEvent {
    /// End the episode now and keep it (with its outcome) in the dataset being recorded.
    Save,
    /// End the episode now without keeping it, and start the next one.
    Discard,
}

/// One env step's command: a TCP twist in the robot's base frame (x forward, y left, z up),
/// the gripper opening, the rear camera's pan rate, and an event, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeleopCommand {
    /// Linear (m/s) then angular (rad/s) TCP velocity, base frame.
    pub twist: [f64; 6],
    /// Gripper opening target: 0 closed, 1 open.
    pub gripper: f64,
    /// Rear camera pan rate (rad/s, positive turns left).
    pub cam_pan: f64,
    /// An event of this step.
    pub event: Option<TeleopEvent>,
}

impl TeleopCommand {
    /// No motion, the gripper at `gripper`.
    pub fn idle(gripper: f64) -> Self {
        Self { twist: [0.0; 6], gripper, cam_pan: 0.0, event: None }
    }
}

/// Speeds at full deflection of a device and the dead zone of its analog axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeleopScale {
    /// TCP speed at full deflection or while a key is held (m/s).
    pub linear: f64,
    /// TCP angular speed at full deflection (rad/s).
    pub angular: f64,
    /// Rear camera pan rate (rad/s).
    pub pan: f64,
    /// Analog deflections below this fraction of the full range count as none (0..1).
    pub dead_zone: f64,
}

impl Default for TeleopScale {
    /// 0.15 m/s, 0.6 rad/s, 0.5 rad/s pan, 10 % dead zone.
    fn default() -> Self {
        Self { linear: 0.15, angular: 0.6, pan: 0.5, dead_zone: 0.1 }
    }
}

impl TeleopScale {
    /// Checks the ranges: speeds positive and within the `ee_twist` action's bounds
    /// (1 m/s, 2 rad/s, 1 rad/s pan), the dead zone in [0, 1).
    pub fn validate(&self) -> Result<()> {
        let pan_max = m4d_controllers::darko::CAM_PAN_VEL_MAX;
        let checks = [
            (
                "--linear-speed",
                self.linear,
                self.linear > 0.0 && self.linear <= 1.0,
                "a speed in (0, 1] m/s".to_owned(),
            ),
            (
                "--angular-speed",
                self.angular,
                self.angular > 0.0 && self.angular <= 2.0,
                "a rate in (0, 2] rad/s".into(),
            ),
            ("--pan-speed", self.pan, self.pan > 0.0 && self.pan <= pan_max, format!("a rate in (0, {pan_max}] rad/s")),
            ("--dead-zone", self.dead_zone, (0.0..1.0).contains(&self.dead_zone), "a fraction in [0, 1)".into()),
        ];
        match checks.into_iter().find(|(_, _, ok, _)| !ok) {
            Some((option, value, _, expected)) => {
                Err(AgentError::InvalidOption { option, value: value.to_string(), expected })
            }
            None => Ok(()),
        }
    }

    /// An analog deflection in [-1, 1] with the dead zone removed and the rest stretched back
    /// to [-1, 1].
    pub fn shape(&self, deflection: f64) -> f64 {
        let d = deflection.clamp(-1.0, 1.0);
        if d.abs() <= self.dead_zone { 0.0 } else { d.signum() * (d.abs() - self.dead_zone) / (1.0 - self.dead_zone) }
    }

    /// The twist of six analog deflections (translation x, y, z, rotation x, y, z in [-1, 1]).
    pub fn twist(&self, deflections: [f64; 6]) -> [f64; 6] {
        std::array::from_fn(|i| self.shape(deflections[i]) * if i < 3 { self.linear } else { self.angular })
    }
}

/// What a hand-held device (SpaceMouse, gamepad) reports at a poll: its six deflections in
/// the base frame (translation x forward, y left, z up, then rotations about them, each in
/// [-1, 1]), whether its gripper button went down, and an event.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HandInput {
    /// Deflections, base frame, in [-1, 1].
    pub deflection: [f64; 6],
    /// The gripper button was pressed since the last poll.
    pub toggle_gripper: bool,
    /// An event button was pressed since the last poll.
    pub event: Option<TeleopEvent>,
}

/// A toggled gripper (a key or a button that opens a closed gripper and closes an open one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperToggle {
    open: bool,
}

impl Default for GripperToggle {
    fn default() -> Self {
        Self { open: true }
    }
}

impl GripperToggle {
    /// Flips the gripper.
    pub fn toggle(&mut self) {
        self.open = !self.open;
    }

    /// Opens it (a new episode).
    pub fn open(&mut self) {
        self.open = true;
    }

    /// The opening target: 1 open, 0 closed.
    pub fn opening(&self) -> f64 {
        if self.open { 1.0 } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dead_zone_is_removed_and_the_rest_stretched() {
        let scale = TeleopScale { dead_zone: 0.2, ..TeleopScale::default() };
        assert_eq!(scale.shape(0.1), 0.0);
        assert_eq!(scale.shape(-0.2), 0.0);
        assert!((scale.shape(0.6) - 0.5).abs() < 1e-12);
        assert_eq!(scale.shape(3.0), 1.0);
        assert_eq!(scale.shape(-1.0), -1.0);
        let twist = scale.twist([1.0, 0.0, -1.0, 0.0, 1.0, 0.0]);
        assert_eq!(twist, [0.15, 0.0, -0.15, 0.0, 0.6, 0.0]);
    }

    #[test]
    fn out_of_range_scales_name_their_option() {
        let bad = TeleopScale { linear: 0.0, ..TeleopScale::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("--linear-speed"));
        let bad = TeleopScale { dead_zone: 1.0, ..TeleopScale::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("--dead-zone"));
        assert!(TeleopScale::default().validate().is_ok());
    }
}
