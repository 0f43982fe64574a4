//! strandhead-render (being written).
