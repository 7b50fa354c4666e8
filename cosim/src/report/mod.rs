//! Reports of simulation runs: figures like the paper's Fig. 14–17 and the table of our results
//! beside the paper's.

pub mod plot;

