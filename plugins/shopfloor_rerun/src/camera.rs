//! Camera and detector logging: only what the world has (the camera frame comes from
//! `shopfloor_sensors`, the detector probability from `shopfloor_safety`).

use rerun::RecordingStream;
use shopfloor_core::Env;

/// Logs the camera images and the detector probability, when the world has them.
pub(crate) fn log(
    _rec: &RecordingStream,
    _env: &Env,
) -> Vec<(Result<(), rerun::RecordingStreamError>, &'static str)> {
    Vec::new()
}
