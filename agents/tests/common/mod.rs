//! Helpers shared by the agents' integration tests.
#![allow(dead_code)]

use m4d_env::EnvConfig;

/// A config without rendering.
pub fn headless_config() -> EnvConfig {
    EnvConfig { render: false, ..EnvConfig::default() }
}
