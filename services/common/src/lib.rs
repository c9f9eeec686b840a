//! What every dmplab service shares: the Zenoh session flags ([`session`]), the payload codec on
//! Zenoh samples and queries ([`payload`]), the typed wire errors ([`wire`]), the size limits on
//! every input ([`limits`]), doubles made finite for the wire ([`finite`]), and the conversions
//! between the wire types (`dmplab-proto`) and the math (`dmp`) ([`convert`]; the task's
//! generalization choices and the uncertainty of an answer in [`generalization`]; Cartesian
//! pose tasks in [`cartesian`]).
//!
//! API boundary: services call [`convert`] to cross between the wire and the math, and never
//! hand-build a wire message from math types elsewhere.

pub mod cartesian;
pub mod convert;
pub mod finite;
pub mod generalization;
pub mod limits;
pub mod payload;
pub mod session;
pub mod wire;

pub use limits::Limits;
pub use session::SessionArgs;
