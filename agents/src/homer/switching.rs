//! HoMeR's switching rule: while the dense policy acts, its mode output (0 keypose, 1 dense,
//! 2 terminate) decides when to return to keypose mode (after five consecutive outputs below
//! 0.5) and when the episode is done (an output above 1.3).

/// Consecutive dense-mode outputs below [`KEYPOSE_BELOW`] that return control to the keypose
/// policy.
pub const KEYPOSE_AFTER: usize = 5;
/// Mode outputs below this count towards the return to keypose mode.
pub const KEYPOSE_BELOW: f64 = 0.5;
/// A mode output above this ends the episode.
pub const TERMINATE_ABOVE: f64 = 1.3;

/// What the dense policy's mode output decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DenseDecision {
    /// The dense policy keeps acting.
    Continue,
    /// Back to the keypose policy.
    Keypose,
    /// The task is done.
    Terminate,
}

/// The switching rule's state: the run of low mode outputs so far.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ModeSwitch {
    below: usize,
}

impl ModeSwitch {
    /// Takes one mode output of the dense policy.
    pub fn observe(&mut self, mode: f64) -> DenseDecision {
        if mode > TERMINATE_ABOVE {
            self.below = 0;
            return DenseDecision::Terminate;
        }
        if mode < KEYPOSE_BELOW {
            self.below += 1;
            if self.below >= KEYPOSE_AFTER {
                self.below = 0;
                return DenseDecision::Keypose;
            }
        } else {
            self.below = 0;
        }
        DenseDecision::Continue
    }

    /// Forgets the run (a new episode, or a new dense segment).
    pub fn reset(&mut self) {
        self.below = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decisions(modes: &[f64]) -> Vec<DenseDecision> {
        let mut switch = ModeSwitch::default();
        modes.iter().map(|&m| switch.observe(m)).collect()
    }

    #[test]
    fn five_low_outputs_in_a_row_return_to_keypose_mode() {
        use DenseDecision::*;
        assert_eq!(decisions(&[0.1, 0.2, 0.3, 0.4, 0.49]), [Continue, Continue, Continue, Continue, Keypose]);
        // an output of 0.5 or more breaks the run
        assert_eq!(
            decisions(&[0.1, 0.1, 0.1, 0.1, 0.9, 0.1, 0.1, 0.1, 0.1, 0.1]),
            [Continue, Continue, Continue, Continue, Continue, Continue, Continue, Continue, Continue, Keypose]
        );
        assert_eq!(decisions(&[1.0, 1.29, 1.31]), [Continue, Continue, Terminate]);
        assert_eq!(decisions(&[0.1, 0.1, 1.5]), [Continue, Continue, Terminate]);
        // after a switch the count starts again
        let mut switch = ModeSwitch::default();
        let runs: Vec<_> = (0..10).map(|_| switch.observe(0.0)).collect();
        assert_eq!(runs.iter().filter(|d| **d == Keypose).count(), 2);
    }
}
