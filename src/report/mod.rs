//! Comparisons and reports (placeholder).
