//! Every controller preset completes the four-phase benchmark for a fixed seed.

use m4d_agents::wbc::{Phase, WbcOptions, run_episode};
use m4d_controllers::Preset;

#[test]
fn each_preset_completes_wbc_two_table() {
    for preset in Preset::PAPER {
        let episode = run_episode(preset, 0, &WbcOptions::default()).unwrap();
        let m = &episode.metrics;
        assert!(m.success, "{}: {:?}", preset.name(), m.failure);
        for phase in Phase::ALL {
            assert!(
                m.phase_times[phase.index()] > 0.5,
                "{}: {} took {} s",
                preset.name(),
                phase.label(),
                m.phase_times[phase.index()]
            );
        }
        assert!((m.total_time - m.phase_times.iter().sum::<f64>()).abs() < 1e-9);
        assert_eq!(m.qp_failures, 0, "{}", preset.name());
        let motion = &m.motion.overall;
        assert!(motion.acc_rms > 0.0 && motion.jerk_rms > motion.acc_rms, "{motion:?}");
        assert!(motion.jerk_rms < motion.jerk_rms_raw, "filtering removes jerk: {motion:?}");
        assert!(m.icn_min > 0.0 && m.icn_min <= m.icn_mean);
        assert!(!episode.trajectory.is_empty());
    }
}

#[test]
fn the_benchmark_is_deterministic() {
    let a = run_episode(Preset::RemQp, 3, &WbcOptions::default()).unwrap();
    let b = run_episode(Preset::RemQp, 3, &WbcOptions::default()).unwrap();
    assert_eq!(a.metrics.phase_times, b.metrics.phase_times);
    assert_eq!(a.metrics.motion, b.metrics.motion);
    assert_eq!(a.trajectory.len(), b.trajectory.len());
}
