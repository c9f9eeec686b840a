//! The generalizer service: stateless. It owns no data: it fetches a task's examples from the
//! library, builds the task model (`dmp::TaskLibrary`, with its GPR fit and, for a task that
//! leaves the bandwidth unset, the leave-one-out choice of c) and caches it by task, rebuilding
//! it in the background on the library's change event while queries keep the previous model.
//! Restarting it loses nothing.
//!
//! Requests arrive by put on `dmplab/generalizer/<task>/query` (answered on
//! `dmplab/policies/<task>/<request-id>`) and by get on the same key (answered in the reply).
//! Requests that command a robot arrive the same two ways on
//! `dmplab/robots/<robot>/execute/<task>`, and their policy is also published on
//! `dmplab/robots/<robot>/trajectory`: the robot is in the key, so the routers' access control
//! decides who may command it; a plain query that names a robot is refused
//! (`INVALID_ARGUMENT`). Each request runs in its own
//! task; model builds and large libraries' queries run on the blocking pool, so a slow build
//! never delays queries of other tasks and many queries are served in parallel.
//!
//! Every answer carries its uncertainty and where the query lies relative to the examples
//! under the task's extrapolation policy (`dmplab_common::generalization`); a get on
//! `dmplab/generalizer/<task>/model` tells how the model was built.
//!
//! Module map: `cartesian` (pose tasks: the library beside the position part, answers with the
//! goal orientation's extrapolation check), `model` (task models and their cache, which the robot agents embed too),
//! `replicas` (which replica answers a request, and taking over from one that died), `service`
//! (the Zenoh shell).

pub mod cartesian;
pub mod model;
pub mod replicas;
pub mod service;

pub use model::{ModelCache, TaskModel, follow_changes};
pub use service::{GeneralizerService, serve, serve_with_limits};
