//! Results of a campaign: one file per design point, written atomically the
//! moment the point finishes, and the combined table.

pub mod atomic;
