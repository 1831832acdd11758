//! HoMeR's labels from a recorded demonstration, without hand annotation: the episode's task
//! phases cut it into segments, each a keypose segment (the TCP goes to where the segment ends)
//! or a dense one (fine motion near the object, the goal or the handle).
//!
//! Phases to modes: `navigate` is a base keypose, `carry` an arm keypose (whole-body control
//! moves the base as the TCP needs), `grasp`, `place` and `open` are dense, and the last step
//! terminates. A keypose step's label is the pose of the TCP (and the gripper opening) at its
//! segment's last step. The dense policy's mode scalar is 0 in keypose segments, 1 in dense
//! ones and 2 at the end (HoMeR's thresholds 0.5 and 1.3 separate them).

use super::{EpisodeData, PROPRIO_FIELDS};

/// What the policy does at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyposeMode {
    /// Move the TCP to an arm keypose.
    ArmKeypose = 0,
    /// Fine motion by the dense policy.
    Dense = 1,
    /// The task is done.
    Terminate = 2,
    /// Move to a base keypose (navigation).
    BaseKeypose = 3,
}

impl KeyposeMode {
    /// The mode of a task phase (`None`: a phase no HoMeR mode stands for, e.g. the controller
    /// benchmark's).
    pub fn of_phase(phase: &str) -> Option<Self> {
        match phase {
            "navigate" => Some(KeyposeMode::BaseKeypose),
            "carry" => Some(KeyposeMode::ArmKeypose),
            "grasp" | "place" | "open" => Some(KeyposeMode::Dense),
            _ => None,
        }
    }

    /// The mode of an index of the keypose network's mode head (`nets::keypose::MODE_NAMES`).
    pub fn from_index(index: usize) -> Option<Self> {
        [KeyposeMode::ArmKeypose, KeyposeMode::Dense, KeyposeMode::Terminate, KeyposeMode::BaseKeypose]
            .get(index)
            .copied()
    }

    /// The dense policy's mode scalar for steps of this mode.
    pub fn dense_target(self) -> f32 {
        match self {
            KeyposeMode::ArmKeypose | KeyposeMode::BaseKeypose => 0.0,
            KeyposeMode::Dense => 1.0,
            KeyposeMode::Terminate => 2.0,
        }
    }
}

/// The labels of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLabel {
    /// The mode.
    pub mode: KeyposeMode,
    /// The step whose TCP pose is this step's keypose: its segment's last step.
    pub keypose_step: usize,
    /// The keypose: TCP position (3), quaternion w, x, y, z (w >= 0), gripper opening.
    pub keypose: [f32; 8],
}

/// The labels of every step of `data`; `None` when a phase has no mode.
pub fn keypose_labels(data: &EpisodeData) -> Option<Vec<StepLabel>> {
    let steps = data.meta.steps;
    let phase = |t: usize| data.meta.phases[usize::from(data.phase[t])].as_str();
    let modes: Vec<KeyposeMode> = (0..steps).map(|t| KeyposeMode::of_phase(phase(t))).collect::<Option<_>>()?;
    let width = PROPRIO_FIELDS.len();
    let gripper = PROPRIO_FIELDS.iter().position(|f| *f == "gripper").expect("a gripper field");
    let keypose_at = |t: usize| -> [f32; 8] {
        let p = &data.proprio[t * width..(t + 1) * width];
        let sign = if p[3] < 0.0 { -1.0 } else { 1.0 };
        [p[0], p[1], p[2], sign * p[3], sign * p[4], sign * p[5], sign * p[6], p[gripper]]
    };
    let mut labels = Vec::with_capacity(steps);
    let mut start = 0;
    while start < steps {
        let end =
            (start..steps).find(|&t| t + 1 == steps || modes[t + 1] != modes[start]).expect("ends by the last step");
        for _ in start..=end {
            labels.push(StepLabel { mode: modes[start], keypose_step: end, keypose: keypose_at(end) });
        }
        start = end + 1;
    }
    if let Some(last) = labels.last_mut() {
        last.mode = KeyposeMode::Terminate;
    }
    Some(labels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{DatasetSpec, EE_GOAL_LEN, JOINT_VELOCITY_LEN};

    #[test]
    fn phases_become_segments_ending_in_their_keyposes() {
        let spec = DatasetSpec::bare("pick-place-easy", 0);
        let mut data = EpisodeData::new(spec.episode_meta(0));
        let phases = ["navigate", "navigate", "grasp", "grasp", "grasp", "carry", "carry", "place"];
        for (t, phase) in phases.iter().enumerate() {
            let mut proprio = [0.0; 19];
            proprio[0] = t as f64;
            proprio[3] = -1.0; // w < 0: the label flips the quaternion
            proprio[18] = if t < 4 { 1.0 } else { 0.0 };
            data.push(&[], &proprio, &[0.0; EE_GOAL_LEN], &[0.0; JOINT_VELOCITY_LEN], phase).unwrap();
        }
        let labels = keypose_labels(&data).unwrap();
        let modes: Vec<KeyposeMode> = labels.iter().map(|l| l.mode).collect();
        use KeyposeMode::*;
        assert_eq!(modes, [BaseKeypose, BaseKeypose, Dense, Dense, Dense, ArmKeypose, ArmKeypose, Terminate]);
        let ends: Vec<usize> = labels.iter().map(|l| l.keypose_step).collect();
        assert_eq!(ends, [1, 1, 4, 4, 4, 6, 6, 7]);
        assert_eq!(labels[0].keypose, [1.0, 0.0, 0.0, 1.0, -0.0, -0.0, -0.0, 1.0]);
        assert_eq!(labels[5].keypose[0], 6.0);
        assert_eq!(labels[5].keypose[7], 0.0, "closed at the carry's end");
        assert_eq!(
            labels.iter().map(|l| l.mode.dense_target()).collect::<Vec<_>>(),
            [0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 2.0]
        );
        // a phase without a mode (the controller benchmark's) gives no labels
        let mut benchmark = EpisodeData::new(spec.episode_meta(1));
        benchmark.push(&[], &[0.0; 19], &[0.0; EE_GOAL_LEN], &[0.0; JOINT_VELOCITY_LEN], "nav_a").unwrap();
        assert!(keypose_labels(&benchmark).is_none());
    }
}
