//! Reports of simulation runs: figures like the paper's (Fig. 14–17).

pub mod plot;
