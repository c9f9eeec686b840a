//! Task-specific generalization (Section II-B to II-D, Figs. 1 and 2) and how it is judged
//! (Section III).
//!
//! This folder owns
//!
//! * [`library`]: [`TaskLibrary`](library::TaskLibrary), the examples of one task and the
//!   answer to a query: g, tau (or Omega) and extras by GPR ([`crate::regression::gpr`]), w by
//!   LWR ([`crate::regression::lwr`]), assembled into the DMP of eq (2);
//! * [`bandwidth`]: choosing the bandwidth c of eq (15) by the validation-set error (Fig. 11);
//! * [`evaluate`]: the reproduction errors of eqs (18)-(19) of a policy against a reference
//!   trajectory;
//! * [`hull`]: whether a query lies inside the convex hull of the example queries (interpolation)
//!   or outside (extrapolation), reported with every answer;
//! * [`evidence`]: how much the examples back an answer: kernel mass and effective number of
//!   examples behind w, and how far a query lies outside the examples in eq (15) spacing units.

pub mod bandwidth;
pub mod evaluate;
pub mod evidence;
pub mod hull;
pub mod library;
