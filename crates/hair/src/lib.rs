//! strandhead-hair (being written).
