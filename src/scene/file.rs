//! The scene file format (serde) and its validation. Placeholder until issue 2's loader lands.

use super::Scene;
use std::path::Path;

/// Read and validate a scene file.
pub fn load(path: &Path) -> Result<Scene, crate::Error> {
    let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
    parse(&text, path)
}

/// Parse and validate scene text.
pub fn parse(_text: &str, source: &Path) -> Result<Scene, crate::Error> {
    Err(crate::Error::input(source, "", "scene loader not written yet"))
}
