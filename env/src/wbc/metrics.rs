//! Per-episode metrics of the benchmark.
//!
//! EE acceleration and jerk are computed from the TCP position sampled at every control tick
//! (100 Hz by default): velocity, acceleration and jerk by first, second and third backward
//! differences of the samples divided by the tick period, then the root mean square of their
//! Euclidean norms over the whole episode.

/// The four phases of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Navigate to Table A.
    NavA,
    /// Grasp and lift the object.
    DeskA,
    /// Navigate to Table B holding the object.
    NavB,
    /// Place the object and lift the arm.
    DeskB,
}

impl Phase {
    /// The phases in order.
    pub const ALL: [Phase; 4] = [Phase::NavA, Phase::DeskA, Phase::NavB, Phase::DeskB];

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::NavA => "nav_a",
            Phase::DeskA => "desk_a",
            Phase::NavB => "nav_b",
            Phase::DeskB => "desk_b",
        }
    }

    /// The row label of the paper's Table II.
    pub fn label(self) -> &'static str {
        match self {
            Phase::NavA => "Nav A (to Table A)",
            Phase::DeskA => "Desk A (grasp+lift)",
            Phase::NavB => "Nav B (to Table B)",
            Phase::DeskB => "Desk B (place+lift)",
        }
    }

    /// Index in [`Phase::ALL`].
    pub fn index(self) -> usize {
        Phase::ALL.iter().position(|p| *p == self).expect("listed")
    }
}

/// RMS of TCP acceleration and jerk from positions sampled every `dt` seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MotionStats {
    /// RMS of the acceleration norm (m/s^2).
    pub acc_rms: f64,
    /// RMS of the jerk norm (m/s^3).
    pub jerk_rms: f64,
    /// Path length of the TCP (m).
    pub path_length: f64,
}

impl MotionStats {
    /// Statistics of a position trace.
    pub fn of(positions: &[[f64; 3]], dt: f64) -> Self {
        let diff = |xs: &[[f64; 3]]| -> Vec<[f64; 3]> {
            xs.windows(2).map(|w| std::array::from_fn(|k| (w[1][k] - w[0][k]) / dt)).collect()
        };
        let rms = |xs: &[[f64; 3]]| {
            if xs.is_empty() {
                0.0
            } else {
                (xs.iter().map(|v| v.iter().map(|c| c * c).sum::<f64>()).sum::<f64>() / xs.len() as f64).sqrt()
            }
        };
        let velocity = diff(positions);
        let acceleration = diff(&velocity);
        let jerk = diff(&acceleration);
        let path_length = velocity.iter().map(|v| v.iter().map(|c| c * c).sum::<f64>().sqrt() * dt).sum();
        Self { acc_rms: rms(&acceleration), jerk_rms: rms(&jerk), path_length }
    }
}

/// What one benchmark episode measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeMetrics {
    /// The object ended inside the container, released.
    pub success: bool,
    /// Why the episode failed, if it did.
    pub failure: Option<String>,
    /// Seconds spent in each phase, in [`Phase::ALL`] order (phases not reached count 0).
    pub phase_times: [f64; 4],
    /// Seconds from start to the end of Desk B (or to the failure).
    pub total_time: f64,
    /// TCP motion statistics over the episode.
    pub motion: MotionStats,
    /// Mean ICN of the whole-body Jacobian along the episode.
    pub icn_mean: f64,
    /// Lowest ICN along the episode.
    pub icn_min: f64,
    /// Mean QP solve time (microseconds).
    pub solve_us_mean: f64,
    /// Longest QP solve time (microseconds).
    pub solve_us_max: f64,
    /// Ticks whose solve failed (the safe command was sent).
    pub qp_failures: usize,
    /// Control ticks run.
    pub ticks: usize,
    /// Whether the robot touched the scene outside the allowed contacts.
    pub collided: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_acceleration_has_zero_jerk() {
        let dt = 0.01;
        let positions: Vec<[f64; 3]> = (0..100)
            .map(|k| {
                let t = k as f64 * dt;
                [0.5 * 2.0 * t * t, 0.0, 0.0]
            })
            .collect();
        let stats = MotionStats::of(&positions, dt);
        assert!((stats.acc_rms - 2.0).abs() < 1e-9, "{stats:?}");
        assert!(stats.jerk_rms < 1e-6, "{stats:?}");
        assert!((stats.path_length - 0.5 * 2.0 * 0.99f64.powi(2)).abs() < 1e-9);
    }
}
