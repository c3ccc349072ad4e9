//! The standard plugin set the CLI builds worlds from.

use shopfloor_core::PluginSet;

/// Sensors (GPS, IMU, encoders, camera, EKF, observation assembly), the safety arbiter and
/// the social-force pedestrians, on top of the core (physics, mission, people).
pub fn standard_plugins() -> PluginSet {
    PluginSet::new()
        .with(shopfloor_sensors::SensorsPlugin)
        .with(shopfloor_safety::SafetyPlugin)
        .with(shopfloor_social_force::SocialForcePlugin::default())
}
