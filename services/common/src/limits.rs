//! Size limits on every input a service accepts, so hostile or mistaken input is refused with a
//! typed error before it costs memory or time.
//!
//! Two kinds of check, in this order:
//! 1. **Payload bytes**, before decoding ([`Limits::check_payload`]). Zenoh hands a service each
//!    payload fully in memory, so its length is known before a byte is decoded. Decoding is
//!    then bounded by that length: prost decodes a repeated field by growing its vector as it
//!    reads elements, each of which takes at least one byte of input, and never reserves from a
//!    length prefix beyond the bytes present (likewise serde_json for proto3 JSON); so a
//!    decoded message holds at most a small multiple of its payload size, without re-implementing
//!    the decoders here.
//! 2. **Counts**, after decoding and before anything is built from a size the message states
//!    (samples per demonstration, DOFs, basis functions, examples, query dimension, extras, name
//!    lists): these bound the work (fitting is linear in samples times basis functions, GPR
//!    cubic in examples) and the memory of what is built from them (an `n_basis` of 4e9 in a
//!    task configuration is a few bytes on the wire).
//!
//! Each breach is INVALID_ARGUMENT (a value out of range, in the wire's words) naming the field,
//! the limit and its value. The defaults are generous for the paper's robots (the largest
//! seeded task has 45 examples of a few hundred samples of 7 DOFs) and small enough that a
//! service on a laptop survives the worst message they let through.

use crate::wire::error;
use dmplab_proto::v1::{self, ErrorCode};

/// One kind of message a service receives, for its payload limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Payload {
    /// A demonstration batch (`dmplab/library/<task>/store`).
    Store,
    /// One demonstration put on `dmplab/library/<task>/demos/<id>`.
    Demonstration,
    /// A delete request (`dmplab/library/<task>/delete`).
    Delete,
    /// A task configuration (`dmplab/library/<task>/config`).
    Config,
    /// A generalization request (`dmplab/generalizer/<task>/query`).
    Query,
    /// A policy on a robot's trajectory key.
    Policy,
    /// A target update on a robot's target key.
    Target,
    /// A teacher sample or a coaching session's start request (`dmplab/coach/<session>/...`).
    Coach,
}

/// The limits of one service; see the module documentation for when each is checked. Every
/// field is a `dmplab library|generalizer|agent|up` flag of the same name (`--max-store-bytes`,
/// ...).
#[derive(clap::Args, Debug, Clone, PartialEq, Eq)]
pub struct Limits {
    /// Largest demonstration batch payload (bytes).
    #[arg(long, value_name = "BYTES", default_value_t = Limits::DEFAULT.max_store_bytes)]
    pub max_store_bytes: usize,
    /// Largest single-demonstration put payload (bytes).
    #[arg(long, value_name = "BYTES", default_value_t = Limits::DEFAULT.max_demonstration_bytes)]
    pub max_demonstration_bytes: usize,
    /// Largest delete request, task configuration, generalization request or target update
    /// payload (bytes).
    #[arg(long, value_name = "BYTES", default_value_t = Limits::DEFAULT.max_request_bytes)]
    pub max_request_bytes: usize,
    /// Largest policy payload a robot agent accepts (bytes).
    #[arg(long, value_name = "BYTES", default_value_t = Limits::DEFAULT.max_policy_bytes)]
    pub max_policy_bytes: usize,
    /// Most samples in one demonstration.
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_samples)]
    pub max_samples: usize,
    /// Most DOFs of a demonstration, task or policy.
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_dofs)]
    pub max_dofs: usize,
    /// Most basis functions (a task's n_basis, a policy's centers).
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_basis)]
    pub max_basis: usize,
    /// Most examples of one task (and demonstrations of one batch).
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_examples)]
    pub max_examples: usize,
    /// Largest query dimension.
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_query_dim)]
    pub max_query_dim: usize,
    /// Most extras (task parameters beyond the DMP, e.g. a release time).
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_extras)]
    pub max_extras: usize,
    /// Most entries of any other list of names (the ids of a delete request, a
    /// demonstration's metadata).
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_names)]
    pub max_names: usize,
    /// Most task models a generalizer (or an agent, to re-generalize) keeps built; the least
    /// recently used is evicted first.
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT.max_cached_models)]
    pub max_cached_models: usize,
}

const MIB: usize = 1 << 20;

impl Limits {
    /// The defaults (also those of the flags).
    pub const DEFAULT: Limits = Limits {
        max_store_bytes: 64 * MIB,
        max_demonstration_bytes: 16 * MIB,
        max_request_bytes: MIB,
        max_policy_bytes: 16 * MIB,
        max_samples: 100_000,
        max_dofs: 64,
        max_basis: 1_000,
        max_examples: 10_000,
        max_query_dim: 64,
        max_extras: 64,
        max_names: 10_000,
        max_cached_models: 64,
    };

    /// The payload limit of `kind` (bytes) and its name.
    pub fn payload_limit(&self, kind: Payload) -> (usize, &'static str) {
        match kind {
            Payload::Store => (self.max_store_bytes, "max_store_bytes"),
            Payload::Demonstration => (self.max_demonstration_bytes, "max_demonstration_bytes"),
            Payload::Policy => (self.max_policy_bytes, "max_policy_bytes"),
            Payload::Delete
            | Payload::Config
            | Payload::Query
            | Payload::Target
            | Payload::Coach => (self.max_request_bytes, "max_request_bytes"),
        }
    }

    /// Refuses a payload of `len` bytes beyond the limit of `kind`; call before decoding.
    pub fn check_payload(&self, kind: Payload, len: usize) -> Result<(), v1::Error> {
        let (limit, name) = self.payload_limit(kind);
        if len > limit {
            return Err(breach(
                format!("a {len}-byte {kind:?} payload exceeds the limit {name} = {limit} bytes"),
                "payload",
            ));
        }
        Ok(())
    }

    /// Checks a demonstration batch: the number of demonstrations, each demonstration, and
    /// the configuration it carries.
    pub fn check_batch(&self, batch: &v1::DemonstrationBatch) -> Result<(), v1::Error> {
        count(
            batch.demonstrations.len(),
            self.max_examples,
            "max_examples",
            "demonstrations",
        )?;
        for (i, d) in batch.demonstrations.iter().enumerate() {
            self.check_demonstration(d)
                .map_err(|e| prefixed(e, &format!("demonstrations[{i}]")))?;
        }
        if let Some(c) = &batch.config {
            self.check_config(c).map_err(|e| prefixed(e, "config"))?;
        }
        Ok(())
    }

    /// Checks the sizes of one demonstration.
    pub fn check_demonstration(&self, d: &v1::Demonstration) -> Result<(), v1::Error> {
        count(d.times.len(), self.max_samples, "max_samples", "times")?;
        let values = self.max_samples.saturating_mul(self.max_dofs);
        for (len, field) in [
            (d.positions.len(), "positions"),
            (d.velocities.len(), "velocities"),
            (d.accelerations.len(), "accelerations"),
        ] {
            if len > values {
                return Err(breach(
                    format!(
                        "{len} {field} exceed max_samples x max_dofs = {} x {} values",
                        self.max_samples, self.max_dofs
                    ),
                    field,
                ));
            }
        }
        // Cartesian: four quaternion components per sample.
        let quaternion_values = self.max_samples.saturating_mul(4);
        if d.orientations.len() > quaternion_values {
            return Err(breach(
                format!(
                    "{} orientations exceed max_samples x 4 = {quaternion_values} values",
                    d.orientations.len()
                ),
                "orientations",
            ));
        }
        count(d.dof_names.len(), self.max_dofs, "max_dofs", "dof_names")?;
        if !d.times.is_empty() {
            count(
                d.positions.len() / d.times.len(),
                self.max_dofs,
                "max_dofs",
                "positions",
            )?;
        }
        count(d.query.len(), self.max_query_dim, "max_query_dim", "query")?;
        count(d.extras.len(), self.max_extras, "max_extras", "extras")?;
        count(d.metadata.len(), self.max_names, "max_names", "metadata")
    }

    /// Checks the sizes of a task configuration.
    pub fn check_config(&self, c: &v1::TaskConfig) -> Result<(), v1::Error> {
        count(c.n_basis as usize, self.max_basis, "max_basis", "n_basis")?;
        count(c.dof_names.len(), self.max_dofs, "max_dofs", "dof_names")?;
        count(
            c.extra_names.len(),
            self.max_extras,
            "max_extras",
            "extra_names",
        )
    }

    /// Checks the number of examples a task would hold.
    pub fn check_examples(&self, examples: usize) -> Result<(), v1::Error> {
        count(
            examples,
            self.max_examples,
            "max_examples",
            "demonstrations",
        )
    }

    /// Checks a delete request's id list.
    pub fn check_delete(&self, d: &v1::DeleteRequest) -> Result<(), v1::Error> {
        count(d.ids.len(), self.max_names, "max_names", "ids")
    }

    /// Checks a generalization request's query.
    pub fn check_request(&self, r: &v1::GeneralizeRequest) -> Result<(), v1::Error> {
        count(r.query.len(), self.max_query_dim, "max_query_dim", "query")
    }

    /// Checks a target update's query.
    pub fn check_target(&self, t: &v1::TargetUpdate) -> Result<(), v1::Error> {
        count(t.query.len(), self.max_query_dim, "max_query_dim", "query")
    }

    /// Checks a teacher sample: its positions and DOF names.
    pub fn check_teacher_sample(&self, t: &v1::TeacherSample) -> Result<(), v1::Error> {
        count(t.positions.len(), self.max_dofs, "max_dofs", "positions")?;
        count(t.dof_names.len(), self.max_dofs, "max_dofs", "dof_names")
    }

    /// Checks a coaching session's start request: query, DOF mapping, basis and the task
    /// configuration it carries.
    pub fn check_coach_start(&self, s: &v1::CoachStart) -> Result<(), v1::Error> {
        count(s.query.len(), self.max_query_dim, "max_query_dim", "query")?;
        count(
            s.teacher_dofs.len(),
            self.max_dofs,
            "max_dofs",
            "teacher_dofs",
        )?;
        count(s.joints.len(), self.max_dofs, "max_dofs", "joints")?;
        if let Some(o) = &s.options {
            count(
                o.n_basis as usize,
                self.max_basis,
                "max_basis",
                "options.n_basis",
            )?;
        }
        if let Some(c) = &s.config {
            self.check_config(c).map_err(|e| prefixed(e, "config"))?;
        }
        Ok(())
    }

    /// Checks the sizes of a policy, its goal model included.
    pub fn check_policy(&self, p: &v1::Policy) -> Result<(), v1::Error> {
        count(p.centers.len(), self.max_basis, "max_basis", "centers")?;
        count(p.goal.len(), self.max_dofs, "max_dofs", "goal")?;
        count(p.dof_names.len(), self.max_dofs, "max_dofs", "dof_names")?;
        count(p.query.len(), self.max_query_dim, "max_query_dim", "query")?;
        count(p.extras.len(), self.max_extras, "max_extras", "extras")?;
        count(
            p.extra_names.len(),
            self.max_extras,
            "max_extras",
            "extra_names",
        )?;
        if let Some(m) = &p.goal_model {
            count(
                m.query_dim as usize,
                self.max_query_dim,
                "max_query_dim",
                "goal_model.query_dim",
            )?;
            count(m.goals.len(), self.max_dofs, "max_dofs", "goal_model.goals")?;
            let queries = self.max_examples.saturating_mul(self.max_query_dim);
            if m.training_queries.len() > queries {
                return Err(breach(
                    format!(
                        "{} training query values exceed max_examples x max_query_dim = {} x {}",
                        m.training_queries.len(),
                        self.max_examples,
                        self.max_query_dim
                    ),
                    "goal_model.training_queries",
                ));
            }
        }
        Ok(())
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn breach(message: String, field: &str) -> v1::Error {
    error(ErrorCode::InvalidArgument, message, field)
}

fn prefixed(mut e: v1::Error, prefix: &str) -> v1::Error {
    e.field = format!("{prefix}.{}", e.field);
    e
}

/// Refuses `len` beyond `limit`, naming the limit and the field.
fn count(len: usize, limit: usize, name: &str, field: &str) -> Result<(), v1::Error> {
    if len > limit {
        return Err(breach(
            format!("{len} {field} exceed the limit {name} = {limit}"),
            field,
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Limits {
        Limits {
            max_store_bytes: 100,
            max_demonstration_bytes: 50,
            max_request_bytes: 10,
            max_policy_bytes: 40,
            max_samples: 5,
            max_dofs: 2,
            max_basis: 3,
            max_examples: 2,
            max_query_dim: 2,
            max_extras: 1,
            max_names: 2,
            max_cached_models: 1,
        }
    }

    /// Asserts `r` is INVALID_ARGUMENT on `field`, with a message naming `limit`.
    fn breached(r: Result<(), v1::Error>, field: &str, limit: &str) {
        let e = r.expect_err("a breach");
        assert_eq!(e.code, ErrorCode::InvalidArgument as i32);
        assert_eq!(e.field, field, "{}", e.message);
        assert!(e.message.contains(limit), "{}", e.message);
    }

    #[test]
    fn payloads_beyond_their_kind_limit_are_refused_naming_the_limit() {
        let l = small();
        for (kind, limit, name) in [
            (Payload::Store, 100, "max_store_bytes = 100"),
            (Payload::Demonstration, 50, "max_demonstration_bytes = 50"),
            (Payload::Policy, 40, "max_policy_bytes = 40"),
            (Payload::Query, 10, "max_request_bytes = 10"),
            (Payload::Target, 10, "max_request_bytes = 10"),
            (Payload::Config, 10, "max_request_bytes = 10"),
            (Payload::Delete, 10, "max_request_bytes = 10"),
            (Payload::Coach, 10, "max_request_bytes = 10"),
        ] {
            assert!(l.check_payload(kind, limit).is_ok());
            breached(l.check_payload(kind, limit + 1), "payload", name);
        }
    }

    fn demo(samples: usize, dofs: usize) -> v1::Demonstration {
        v1::Demonstration {
            times: vec![0.0; samples],
            positions: vec![0.0; samples * dofs],
            query: vec![0.0],
            ..Default::default()
        }
    }

    #[test]
    fn demonstrations_beyond_samples_dofs_query_extras_or_names_are_refused() {
        let l = small();
        assert!(l.check_demonstration(&demo(5, 2)).is_ok());
        breached(
            l.check_demonstration(&demo(6, 1)),
            "times",
            "max_samples = 5",
        );
        breached(
            l.check_demonstration(&demo(5, 3)),
            "positions",
            "max_samples x max_dofs",
        );
        breached(
            l.check_demonstration(&demo(2, 3)),
            "positions",
            "max_dofs = 2",
        );
        let mut d = demo(2, 1);
        d.dof_names = vec!["a".into(); 3];
        breached(l.check_demonstration(&d), "dof_names", "max_dofs = 2");
        let mut d = demo(2, 1);
        d.velocities = vec![0.0; 11];
        breached(
            l.check_demonstration(&d),
            "velocities",
            "max_samples x max_dofs",
        );
        let mut d = demo(2, 1);
        d.query = vec![0.0; 3];
        breached(l.check_demonstration(&d), "query", "max_query_dim = 2");
        let mut d = demo(2, 1);
        d.extras = vec![0.0; 2];
        breached(l.check_demonstration(&d), "extras", "max_extras = 1");
        let mut d = demo(2, 1);
        d.metadata = (0..3).map(|k| (k.to_string(), String::new())).collect();
        breached(l.check_demonstration(&d), "metadata", "max_names = 2");
    }

    #[test]
    fn batches_beyond_examples_or_with_a_breaching_member_or_config_are_refused() {
        let l = small();
        let batch = |n: usize| v1::DemonstrationBatch {
            demonstrations: vec![demo(2, 1); n],
            ..Default::default()
        };
        assert!(l.check_batch(&batch(2)).is_ok());
        breached(
            l.check_batch(&batch(3)),
            "demonstrations",
            "max_examples = 2",
        );
        let mut b = batch(2);
        b.demonstrations[1] = demo(6, 1);
        breached(l.check_batch(&b), "demonstrations[1].times", "max_samples");
        let mut b = batch(1);
        b.config = Some(v1::TaskConfig {
            n_basis: 4_000_000_000,
            ..Default::default()
        });
        breached(l.check_batch(&b), "config.n_basis", "max_basis = 3");
        breached(l.check_examples(3), "demonstrations", "max_examples = 2");
    }

    #[test]
    fn configs_beyond_basis_dofs_or_extras_are_refused() {
        let l = small();
        let ok = v1::TaskConfig {
            n_basis: 3,
            dof_names: vec!["a".into(); 2],
            extra_names: vec!["e".into()],
            ..Default::default()
        };
        assert!(l.check_config(&ok).is_ok());
        let too = |f: fn(&mut v1::TaskConfig)| {
            let mut c = ok.clone();
            f(&mut c);
            l.check_config(&c)
        };
        breached(too(|c| c.n_basis = 4), "n_basis", "max_basis = 3");
        breached(
            too(|c| c.dof_names.push("b".into())),
            "dof_names",
            "max_dofs",
        );
        breached(
            too(|c| c.extra_names.push("f".into())),
            "extra_names",
            "max_extras",
        );
    }

    #[test]
    fn requests_targets_deletes_beyond_their_limits_are_refused() {
        let l = small();
        let request = v1::GeneralizeRequest {
            query: vec![0.0; 3],
            ..Default::default()
        };
        breached(l.check_request(&request), "query", "max_query_dim = 2");
        let target = v1::TargetUpdate {
            query: vec![0.0; 3],
            ..Default::default()
        };
        breached(l.check_target(&target), "query", "max_query_dim = 2");
        let delete = v1::DeleteRequest {
            ids: vec!["a".into(); 3],
            ..Default::default()
        };
        breached(l.check_delete(&delete), "ids", "max_names = 2");
    }

    #[test]
    fn policies_beyond_basis_dofs_query_extras_or_goal_model_sizes_are_refused() {
        let l = small();
        let ok = v1::Policy {
            centers: vec![0.0; 3],
            goal: vec![0.0; 2],
            query: vec![0.0; 2],
            extras: vec![0.0],
            goal_model: Some(v1::GoalModel {
                query_dim: 2,
                training_queries: vec![0.0; 4],
                goals: vec![Default::default(); 2],
            }),
            ..Default::default()
        };
        assert!(l.check_policy(&ok).is_ok());
        let too = |f: fn(&mut v1::Policy)| {
            let mut p = ok.clone();
            f(&mut p);
            l.check_policy(&p)
        };
        breached(too(|p| p.centers.push(0.0)), "centers", "max_basis = 3");
        breached(too(|p| p.goal.push(0.0)), "goal", "max_dofs = 2");
        breached(too(|p| p.query.push(0.0)), "query", "max_query_dim = 2");
        breached(too(|p| p.extras.push(0.0)), "extras", "max_extras = 1");
        breached(
            too(|p| p.extra_names = vec![String::new(); 2]),
            "extra_names",
            "max_extras",
        );
        breached(
            too(|p| p.goal_model.as_mut().unwrap().query_dim = 3),
            "goal_model.query_dim",
            "max_query_dim",
        );
        breached(
            too(|p| p.goal_model.as_mut().unwrap().training_queries.push(0.0)),
            "goal_model.training_queries",
            "max_examples x max_query_dim",
        );
        breached(
            too(|p| {
                p.goal_model
                    .as_mut()
                    .unwrap()
                    .goals
                    .push(Default::default())
            }),
            "goal_model.goals",
            "max_dofs",
        );
    }

    /// The flags' defaults are [`Limits::DEFAULT`].
    #[test]
    fn flag_defaults_are_the_documented_defaults() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            limits: Limits,
        }
        assert_eq!(Cli::parse_from(["x"]).limits, Limits::DEFAULT);
        let cli = Cli::parse_from(["x", "--max-basis", "7"]);
        assert_eq!(cli.limits.max_basis, 7);
    }
}
