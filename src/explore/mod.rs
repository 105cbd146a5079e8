//! Design-space exploration (docs/hardware.md §Error against run time): sweeps of
//! configuration keys with error, cycles and cost per point, the Pareto frontier, plots,
//! range analysis of the datapaths and proposals of the fewest fraction bits that meet an
//! error target, the error budget that splits an image's error into its sources; sweeps split into shards for batch schedulers and merged back.
//! See `docs/exploration.md`.

pub mod budget;
pub mod pareto;
pub mod plot;
pub mod propose;
pub mod ranges;
pub mod run;
pub mod shard;
pub mod sweep;
pub mod table;
pub mod vary;

pub use budget::{BudgetOptions, Known};
pub use pareto::{ErrorKey, frontier};
pub use propose::{Proposal, Target, propose};
pub use ranges::{RangeReport, analyze};
pub use shard::Shard;
pub use sweep::{Outcome, Sweep};
pub use table::{MergeReport, Table, merge};
pub use vary::{Grid, Vary};
