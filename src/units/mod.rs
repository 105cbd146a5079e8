//! The five pipeline units (placeholder).
