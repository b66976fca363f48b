//! Sweeps on a cluster scheduler (Slurm): which shard an array task is, read from the
//! scheduler's environment and checked against what the sweep states ([`slurm`]), and
//! the job scripts `gearc cluster slurm` writes for a sweep and its dependent merge
//! ([`script`]). Everything here is pure: the environment and the node's CPUs are
//! passed in, so the rules are unit-tested without a scheduler; the command line reads
//! them.

pub mod script;
pub mod slurm;
