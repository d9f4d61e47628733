//! Footprint core library.
