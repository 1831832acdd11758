//! Exponential moving average of the weights (Diffusion Policy's `EMAModel`): the decay warms
//! up as 1 - (1 + step / inv_gamma)^-power, clamped to [min_decay, max_decay].

/// The EMA schedule.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EmaSchedule {
    /// Default 1.
    pub inv_gamma: f64,
    /// Default 0.75.
    pub power: f64,
    /// Default 0.
    pub min_decay: f64,
    /// Default 0.9999.
    pub max_decay: f64,
}

impl Default for EmaSchedule {
    fn default() -> Self {
        Self { inv_gamma: 1.0, power: 0.75, min_decay: 0.0, max_decay: 0.9999 }
    }
}

impl EmaSchedule {
    /// The decay after `step` optimiser steps (0 before the first).
    pub fn decay(&self, step: u64) -> f64 {
        if step == 0 {
            return 0.0;
        }
        let value = 1.0 - (1.0 + step as f64 / self.inv_gamma).powf(-self.power);
        value.clamp(self.min_decay, self.max_decay)
    }

    /// Updates the averaged weights in place: ema = decay * ema + (1 - decay) * weights.
    pub fn update(&self, step: u64, ema: &mut [f32], weights: &[f32]) {
        let d = self.decay(step);
        for (e, &w) in ema.iter_mut().zip(weights) {
            *e = (d * *e as f64 + (1.0 - d) * w as f64) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_decay_warms_up_and_the_update_averages() {
        let ema = EmaSchedule::default();
        assert_eq!(ema.decay(0), 0.0);
        assert!((ema.decay(1) - (1.0 - 2f64.powf(-0.75))).abs() < 1e-12);
        assert!((ema.decay(10) - (1.0 - 11f64.powf(-0.75))).abs() < 1e-12);
        assert_eq!(ema.decay(10_000_000_000), 0.9999);
        let mut averaged = [1.0f32, 2.0];
        // the first update copies the weights (decay 0 at step 0)
        ema.update(0, &mut averaged, &[3.0, 4.0]);
        assert_eq!(averaged, [3.0, 4.0]);
        let d = ema.decay(5);
        ema.update(5, &mut averaged, &[5.0, 0.0]);
        assert!((averaged[0] as f64 - (d * 3.0 + (1.0 - d) * 5.0)).abs() < 1e-6);
        assert!((averaged[1] as f64 - d * 4.0).abs() < 1e-6);
    }
}
