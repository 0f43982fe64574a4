//! strandhead-head (being written).
