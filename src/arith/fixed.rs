//! Runtime fixed-point formats (issue 4). Placeholder until the fixed-point work lands.
