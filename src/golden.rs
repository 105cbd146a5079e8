//! The golden renderer (placeholder).
