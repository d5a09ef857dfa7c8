//! The simplified planar models of spec §1-3.
