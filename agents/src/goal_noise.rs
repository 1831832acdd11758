//! Noise injection for demonstrations (DART, Laskey et al., 2017): the expert's TCP goal is
//! moved by a slowly varying random offset before the controller executes it, while the
//! recorded label stays the expert's own goal. The demonstrations then show the expert bringing
//! the robot back from small deviations, states that a learned policy drifts into and that
//! clean demonstrations never visit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{AgentError, Result};
use m4d_env::action::Action;

/// Largest accepted standard deviation of the offset (m).
pub const MAX_GOAL_NOISE: f64 = 0.2;
/// Correlation of the offset from one env step to the next: at 10 Hz it wanders on a time
/// scale of about a second, slow enough for the controller to follow, so the robot really
/// deviates (white noise at 10 Hz would mostly be filtered out by the tracking).
const STEP_CORRELATION: f64 = 0.9;

/// A first-order autoregressive offset of the TCP goal position, the same process on each
/// axis with stationary standard deviation `sigma`, starting at zero. Seeded per episode.
#[derive(Debug, Clone)]
pub struct GoalNoise {
    sigma: f64,
    offset: [f64; 3],
    rng: ChaCha8Rng,
}

impl GoalNoise {
    /// The offset process of the episode `seed` with standard deviation `sigma` (m, 0 to
    /// [`MAX_GOAL_NOISE`]).
    pub fn new(sigma: f64, seed: u64) -> Result<Self> {
        if !(0.0..=MAX_GOAL_NOISE).contains(&sigma) {
            return Err(AgentError::InvalidOption {
                option: "--goal-noise",
                value: sigma.to_string(),
                expected: format!("a standard deviation from 0 to {MAX_GOAL_NOISE} m"),
            });
        }
        Ok(Self { sigma, offset: [0.0; 3], rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6a0a_1000) })
    }

    /// The action to execute for `action`: an `ee_goal` with its position moved by the next
    /// offset; other actions, and every action at zero noise, exactly as they are.
    pub fn perturb(&mut self, action: &Action) -> Action {
        let Action::EeGoal(goal) = action else { return *action };
        if self.sigma == 0.0 {
            return *action;
        }
        let innovation = self.sigma * (1.0 - STEP_CORRELATION * STEP_CORRELATION).sqrt();
        let mut moved = *goal;
        for (offset, position) in self.offset.iter_mut().zip(moved.pose.pos.iter_mut()) {
            let draw: f64 = StandardNormal.sample(&mut self.rng);
            *offset = STEP_CORRELATION * *offset + innovation * draw;
            *position += *offset;
        }
        Action::EeGoal(moved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use m4d_env::action::EeGoalAction;
    use m4d_env::physics::Pose;

    fn goal() -> Action {
        Action::EeGoal(EeGoalAction {
            pose: Pose { pos: [1.0, 2.0, 0.9], quat: [0.0, 1.0, 0.0, 0.0] },
            gripper: 0.5,
            cam_pan: 0.1,
        })
    }

    fn positions(noise: &mut GoalNoise, steps: usize) -> Vec<[f64; 3]> {
        (0..steps)
            .map(|_| match noise.perturb(&goal()) {
                Action::EeGoal(g) => g.pose.pos,
                _ => unreachable!("ee_goal in, ee_goal out"),
            })
            .collect()
    }

    #[test]
    fn the_offset_has_the_stationary_spread_and_moves_only_the_position() {
        let mut noise = GoalNoise::new(0.05, 3).unwrap();
        let offsets: Vec<f64> = positions(&mut noise, 20_000).iter().map(|p| p[0] - 1.0).collect();
        let mean = offsets.iter().sum::<f64>() / offsets.len() as f64;
        let std = (offsets.iter().map(|o| (o - mean).powi(2)).sum::<f64>() / offsets.len() as f64).sqrt();
        assert!((std - 0.05).abs() < 0.005, "std {std}");
        assert!(mean.abs() < 0.01, "mean {mean}");
        let lag: f64 = offsets.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (offsets.len() as f64 * std * std);
        assert!((lag - STEP_CORRELATION).abs() < 0.03, "lag-one correlation {lag}");
        let Action::EeGoal(moved) = GoalNoise::new(0.05, 3).unwrap().perturb(&goal()) else { unreachable!() };
        let Action::EeGoal(clean) = goal() else { unreachable!() };
        assert_eq!((moved.pose.quat, moved.gripper, moved.cam_pan), (clean.pose.quat, clean.gripper, clean.cam_pan));
        assert_ne!(moved.pose.pos, clean.pose.pos);
    }

    #[test]
    fn the_same_seed_repeats_the_offsets_and_zero_noise_changes_nothing() {
        let a = positions(&mut GoalNoise::new(0.03, 7).unwrap(), 50);
        assert_eq!(a, positions(&mut GoalNoise::new(0.03, 7).unwrap(), 50));
        assert_ne!(a, positions(&mut GoalNoise::new(0.03, 8).unwrap(), 50));
        assert!(positions(&mut GoalNoise::new(0.0, 7).unwrap(), 5).iter().all(|p| *p == [1.0, 2.0, 0.9]));
        for bad in [-0.01, 0.5, f64::NAN] {
            let error = GoalNoise::new(bad, 0).unwrap_err().to_string();
            assert!(error.contains("--goal-noise") && error.contains("0.2"), "{error}");
        }
    }
}
