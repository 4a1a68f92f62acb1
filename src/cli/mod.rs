//! Library side of the command-line tools that are not studies.

pub mod reduce;
pub mod slurm;
