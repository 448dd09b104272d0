//! The shared vocabulary of every layer: the case and result types, errors, file I/O,
//! the method interface, the memo of intermediate results and the memory guard.

pub mod case;
pub mod choice;
pub mod error;
pub mod io;
pub mod memo;
pub mod memory;
pub mod method;
pub mod plot;
