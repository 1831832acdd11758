//! Which steps of a recorded demonstration keep their point cloud: the first and last step of
//! every phase (where HoMeR's keypose policy decides what comes next) and every
//! [`CLOUD_STRIDE`]-th step between them.

use m4d_policy::dataset::EpisodeData;

use crate::error::{AgentError, Result};

/// Steps between the point clouds kept within a phase.
pub const CLOUD_STRIDE: usize = 5;

/// Keeps the clouds of an episode's keyframes as its steps are recorded. The last step of a
/// phase is known only at the next one, so the cloud of the step before is held until then.
#[derive(Debug, Default)]
pub struct KeyframeClouds {
    previous: Option<(String, Vec<f32>)>,
}

/// Attaches `cloud` to `step` of `data` unless that step has one already.
fn keep(data: &mut EpisodeData, step: usize, cloud: &[f32]) -> Result<()> {
    if data.cloud_steps.last() == Some(&(step as u32)) {
        return Ok(());
    }
    data.attach_cloud(step, cloud).map_err(|e| AgentError::Recording(e.to_string()))
}

impl KeyframeClouds {
    /// After the step just pushed to `data`, of `phase`, with the cloud of its observation.
    pub fn record(&mut self, data: &mut EpisodeData, phase: &str, cloud: Vec<f32>) -> Result<()> {
        let step =
            data.meta.steps.checked_sub(1).ok_or_else(|| AgentError::Recording("a cloud before any step".into()))?;
        let changed = self.previous.as_ref().is_none_or(|(previous, _)| previous != phase);
        if let (true, Some((_, before))) = (changed, &self.previous) {
            keep(data, step - 1, before)?;
        }
        if changed || step.is_multiple_of(CLOUD_STRIDE) {
            keep(data, step, &cloud)?;
        }
        self.previous = Some((phase.to_owned(), cloud));
        Ok(())
    }

    /// At the episode's end: the last step keeps its cloud.
    pub fn finish(self, data: &mut EpisodeData) -> Result<()> {
        match self.previous {
            Some((_, cloud)) => keep(data, data.meta.steps - 1, &cloud),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use m4d_policy::dataset::{DatasetSpec, EE_GOAL_LEN, JOINT_VELOCITY_LEN};

    use super::*;

    #[test]
    fn phase_ends_and_every_fifth_step_keep_their_clouds() {
        let spec = DatasetSpec::bare("pick-place-easy", 1);
        let mut data = EpisodeData::new(spec.episode_meta(0));
        let mut keyframes = KeyframeClouds::default();
        let phases = ["navigate"; 7].into_iter().chain(["grasp", "grasp", "carry", "carry", "carry", "carry"]);
        for (t, phase) in phases.enumerate() {
            data.push(&[], &[0.0; 19], &[0.0; EE_GOAL_LEN], &[0.0; JOINT_VELOCITY_LEN], phase).unwrap();
            keyframes.record(&mut data, phase, vec![t as f32; 6]).unwrap();
        }
        keyframes.finish(&mut data).unwrap();
        assert_eq!(data.cloud_steps, [0, 5, 6, 7, 8, 9, 10, 12]);
        // each kept cloud is its own step's
        for (k, &step) in data.cloud_steps.iter().enumerate() {
            assert_eq!(data.cloud(k)[0], step as f32);
        }
    }
}
