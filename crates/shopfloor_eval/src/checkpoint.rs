//! `checkpoint:PATH` policies: a trained network from `shopfloor_learn`, loaded once per arm.

use std::path::Path;
use std::sync::Arc;

use crate::policies::PolicyFactory;

/// The factory for a checkpoint file; fails at once when the file is missing or unreadable.
pub(crate) fn factory(path: &Path) -> Result<Arc<dyn PolicyFactory>, String> {
    if !path.is_file() {
        return Err(format!("checkpoint file {} does not exist", path.display()));
    }
    Err(format!(
        "{}: checkpoint policies need shopfloor_learn's CheckpointPolicy, which this build does not have yet",
        path.display()
    ))
}
