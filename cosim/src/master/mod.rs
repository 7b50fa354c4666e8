//! Master (filled below).
