//! Per-episode metrics of the benchmark.
//!
//! EE acceleration and jerk come from the TCP position sampled at every control tick (100 Hz
//! by default), low-passed by a zero-phase 4th-order Butterworth filter at 10 Hz (SciPy's
//! `sosfiltfilt`): velocity, acceleration and jerk by first, second and third backward
//! differences divided by the tick period, then the root mean square of their Euclidean norms,
//! over the episode and over each phase, and the integral of the squared jerk. The same
//! figures from the unfiltered samples are kept beside them (`*_raw`): differencing three
//! times at 100 Hz amplifies the contact and servo ripple above 10 Hz that no one would call
//! the arm's motion.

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

/// The low-pass filter the motion metrics apply to the TCP position before differentiating:
/// zero-phase (forward and backward) 4th-order Butterworth at 10 Hz.
pub const MOTION_FILTER: (usize, f64) = (4, 10.0);

/// TCP acceleration and jerk of one stretch of motion.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MotionStats {
    /// RMS of the acceleration norm from the filtered position (m/s^2).
    pub acc_rms: f64,
    /// RMS of the jerk norm from the filtered position (m/s^3).
    pub jerk_rms: f64,
    /// Integral of the squared jerk norm over time from the filtered position (m^2/s^5).
    pub jerk_squared_integral: f64,
    /// RMS of the acceleration norm from the raw samples (m/s^2).
    pub acc_rms_raw: f64,
    /// RMS of the jerk norm from the raw samples (m/s^3).
    pub jerk_rms_raw: f64,
    /// Path length of the TCP (m).
    pub path_length: f64,
}

/// The motion statistics of a whole episode and of each phase.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MotionAnalysis {
    /// Over the whole episode.
    pub overall: MotionStats,
    /// Over the samples of each phase, in [`Phase::ALL`] order (zeros for a phase not reached).
    pub phases: [MotionStats; 4],
}

/// Backward differences of a 3-D trace divided by `dt`: one sample shorter.
fn differences(xs: &[[f64; 3]], dt: f64) -> Vec<[f64; 3]> {
    xs.windows(2).map(|w| std::array::from_fn(|k| (w[1][k] - w[0][k]) / dt)).collect()
}

fn squared_norms(xs: &[[f64; 3]]) -> Vec<f64> {
    xs.iter().map(|v| v.iter().map(|c| c * c).sum()).collect()
}

/// Velocity, acceleration and jerk (squared norms) aligned with the position samples: entry k
/// is the backward difference ending at sample k (samples 0 to 2 have no jerk).
struct Derivatives {
    speed: Vec<f64>,
    acc: Vec<f64>,
    jerk: Vec<f64>,
}

impl Derivatives {
    fn of(positions: &[[f64; 3]], dt: f64) -> Self {
        let velocity = differences(positions, dt);
        let acceleration = differences(&velocity, dt);
        let jerk = differences(&acceleration, dt);
        Self {
            speed: squared_norms(&velocity).into_iter().map(f64::sqrt).collect(),
            acc: squared_norms(&acceleration),
            jerk: squared_norms(&jerk),
        }
    }

    /// The part of `series` (which starts at position sample `offset`) over the position
    /// samples `range`.
    fn window<'a>(series: &'a [f64], offset: usize, range: &std::ops::Range<usize>) -> &'a [f64] {
        let from = range.start.max(offset) - offset;
        let to = (range.end.max(offset) - offset).min(series.len());
        &series[from.min(to)..to]
    }

    /// RMS of a series of squared norms over the position samples `range`.
    fn rms(series: &[f64], offset: usize, range: &std::ops::Range<usize>) -> f64 {
        let part = Self::window(series, offset, range);
        if part.is_empty() { 0.0 } else { (part.iter().sum::<f64>() / part.len() as f64).sqrt() }
    }

    fn sum(series: &[f64], offset: usize, range: &std::ops::Range<usize>) -> f64 {
        Self::window(series, offset, range).iter().sum()
    }
}

impl MotionAnalysis {
    /// Statistics of a position trace sampled every `dt` seconds, with the phase of each
    /// sample (`phases.len() == positions.len()`).
    pub fn of(positions: &[[f64; 3]], phases: &[Phase], dt: f64) -> Self {
        let (order, cutoff) = MOTION_FILTER;
        let rate = 1.0 / dt;
        let filtered = match super::butterworth::Butterworth::low_pass(order, cutoff, rate) {
            Ok(filter) => {
                let axes: [Vec<f64>; 3] =
                    std::array::from_fn(|k| filter.filtfilt(&positions.iter().map(|p| p[k]).collect::<Vec<_>>()));
                (0..positions.len()).map(|i| [axes[0][i], axes[1][i], axes[2][i]]).collect()
            }
            // sampled too slowly for a 10 Hz filter: the raw trace stands in
            Err(_) => positions.to_vec(),
        };
        let raw = Derivatives::of(positions, dt);
        let smooth = Derivatives::of(&filtered, dt);
        let stats = |range: std::ops::Range<usize>| MotionStats {
            acc_rms: Derivatives::rms(&smooth.acc, 2, &range),
            jerk_rms: Derivatives::rms(&smooth.jerk, 3, &range),
            jerk_squared_integral: Derivatives::sum(&smooth.jerk, 3, &range) * dt,
            acc_rms_raw: Derivatives::rms(&raw.acc, 2, &range),
            jerk_rms_raw: Derivatives::rms(&raw.jerk, 3, &range),
            path_length: Derivatives::sum(&raw.speed, 1, &range) * dt,
        };
        let overall = stats(0..positions.len());
        let phases = Phase::ALL.map(|phase| {
            let first = phases.iter().position(|p| *p == phase);
            let last = phases.iter().rposition(|p| *p == phase);
            match (first, last) {
                (Some(first), Some(last)) => stats(first..last + 1),
                _ => MotionStats::default(),
            }
        });
        Self { overall, phases }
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
    /// TCP motion statistics over the episode and per phase.
    pub motion: MotionAnalysis,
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
    /// Ticks solved only with the acceleration bounds widened or dropped.
    pub acceleration_relaxed: usize,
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
        // the filter's odd extension bends a parabola at the ends: judge the middle
        let phases: Vec<Phase> =
            (0..100).map(|k| if (20..80).contains(&k) { Phase::DeskA } else { Phase::NavA }).collect();
        let analysis = MotionAnalysis::of(&positions, &phases, dt);
        let stats = analysis.overall;
        assert!((stats.acc_rms_raw - 2.0).abs() < 1e-9, "{stats:?}");
        assert!(stats.jerk_rms_raw < 1e-6, "{stats:?}");
        let middle = analysis.phases[1];
        assert!((middle.acc_rms - 2.0).abs() < 0.03 && middle.jerk_rms < 1.0, "{middle:?}");
        assert!((stats.path_length - 0.5 * 2.0 * 0.99f64.powi(2)).abs() < 1e-9);
    }

    #[test]
    fn the_filter_removes_ripple_above_ten_hertz_and_phases_split_the_trace() {
        let dt = 0.01;
        // a slow 0.5 Hz sway with 1 mm of 40 Hz ripple on top
        let positions: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                let t = k as f64 * dt;
                let sway = 0.1 * (std::f64::consts::PI * t).sin();
                [sway + 0.001 * (2.0 * std::f64::consts::PI * 40.0 * t).sin(), 0.0, 0.0]
            })
            .collect();
        let phases: Vec<Phase> = (0..400).map(|k| if k < 200 { Phase::NavA } else { Phase::DeskA }).collect();
        let analysis = MotionAnalysis::of(&positions, &phases, dt);
        let m = analysis.overall;
        // the sway's jerk is 0.1 pi^3 / sqrt(2) = 2.2 m/s^3; the ripple's is thousands
        assert!(m.jerk_rms_raw > 500.0, "{m:?}");
        assert!(m.jerk_rms < 10.0, "{m:?}");
        assert!((m.jerk_squared_integral - m.jerk_rms.powi(2) * 397.0 * dt).abs() < 1e-6 * m.jerk_squared_integral);
        assert!(analysis.phases[0].jerk_rms > 0.0 && analysis.phases[1].jerk_rms > 0.0);
        assert_eq!(analysis.phases[2], MotionStats::default());
        let split = analysis.phases[0].path_length + analysis.phases[1].path_length;
        assert!((split - m.path_length).abs() < 0.01 * m.path_length, "{split} vs {}", m.path_length);
    }
}
