//! strandhead-io (being written).
