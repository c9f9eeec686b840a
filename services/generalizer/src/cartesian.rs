//! Cartesian (pose) tasks in the generalizer: the [`dmp::CartesianLibrary`] a task model
//! carries beside its position library, and the answer to a query of such a task.
//!
//! The position part is the task model's ordinary [`dmp::TaskLibrary`] over the x, y, z
//! trajectories, so the bandwidth choice (leave-one-out on the position part when the task
//! leaves c unset), the query geometry, the extrapolation policy on the query and the model info
//! are those of joint-space tasks. The Cartesian library is built with the c in force and adds
//! the orientation: eq (12) on its shape weights, GPR on the goal orientation in the tangent
//! space at the examples' mean.
//!
//! The goal orientation has its own extrapolation check, by the task's policy: a generalized
//! goal orientation farther from the examples' mean than the examples' own largest angle plus
//! `TaskConfig.orientation_margin` is refused with `EXTRAPOLATION` under `reject` and answered
//! with a warning under `warn`; beyond `max_goal_spread` (where one tangent space stops being a
//! faithful chart) every policy refuses it.

use crate::model::TaskModel;
use dmp::cartesian::{CartesianExample, CartesianQueryOptions};
use dmp::{CartesianLibrary, Outside};
use dmplab_common::cartesian::{self as wire_cartesian, from_cartesian};
use dmplab_common::convert::PolicyContext;
use dmplab_common::generalization;
use dmplab_common::wire::error;
use dmplab_proto::v1::{self, ErrorCode};
use std::time::Instant;

/// The Cartesian library of a task's validated examples with bandwidth `c`.
pub fn build(
    examples: Vec<CartesianExample>,
    config: &v1::TaskConfig,
    bandwidth: f64,
    ids: &[String],
) -> Result<CartesianLibrary, v1::Error> {
    let math = wire_cartesian::library_config(config, bandwidth)?;
    CartesianLibrary::new(examples, math).map_err(|e| from_cartesian(&e, "", ids))
}

/// The answer to `query` of a Cartesian task: the policy with its provenance, or the typed
/// error (the module docs say when the goal orientation is refused).
pub fn answer(
    model: &TaskModel,
    library: &CartesianLibrary,
    query: &[f64],
    options: &dmp::QueryOptions,
    outside: &Outside,
    ctx: PolicyContext<'_>,
    kinematics: &str,
) -> Result<v1::Policy, v1::Error> {
    let started = Instant::now();
    if ctx.variant != dmp::Variant::OwnGoal {
        return Err(error(
            ErrorCode::InvalidArgument,
            "Cartesian tasks are generalized with the own-goal reading of eq (12) only",
            "options.variant",
        ));
    }
    let opts = CartesianQueryOptions {
        bandwidth: options.bandwidth,
        variance: options.variance,
    };
    let g = library
        .generalize(query, &opts)
        .map_err(|e| from_cartesian(&e, "", &model.ids))?;
    let spread = library.goal_spread();
    let margin = model.config.orientation_margin;
    let beyond = g.goal_orientation_offset - spread;
    let policy = generalization::extrapolation_policy(&model.config);
    if beyond > margin && policy == v1::ExtrapolationPolicy::Reject {
        return Err(v1::Error {
            code: ErrorCode::Extrapolation as i32,
            message: format!(
                "the generalized goal orientation lies {:.2} deg from the examples' mean, {:.2} deg beyond their spread of {:.2} deg (margin {:.2} deg, policy reject)",
                g.goal_orientation_offset.to_degrees(),
                beyond.to_degrees(),
                spread.to_degrees(),
                margin.to_degrees()
            ),
            field: "query".into(),
            hull_distance: dmplab_common::finite::finite_for_wire(outside.hull_distance),
            margin: model.config.extrapolation_margin,
            nearest_example: model
                .ids
                .get(outside.nearest_index)
                .cloned()
                .unwrap_or_default(),
            nearest_distance: dmplab_common::finite::finite_for_wire(outside.nearest_distance),
        });
    }
    let ctx = PolicyContext {
        compute_time_us: started.elapsed().as_secs_f64() * 1e6,
        goal_model: None,
        ..ctx
    };
    let mut p = wire_cartesian::policy_to_wire(&g, library.reference_orientation(), spread, ctx);
    let position = wire_cartesian::position_answer(&g);
    model.annotate(&mut p, &position, outside, kinematics)?;
    if beyond > margin
        && policy == v1::ExtrapolationPolicy::Warn
        && let Some(e) = p.provenance.as_mut().and_then(|p| p.extrapolation.as_mut())
    {
        e.beyond_margin = true;
        let text = format!(
            "the generalized goal orientation lies {:.2} deg beyond the examples' spread of {:.2} deg from their mean (margin {:.2} deg); expect orientation errors beyond the interpolation level",
            beyond.to_degrees(),
            spread.to_degrees(),
            margin.to_degrees()
        );
        e.warning = if e.warning.is_empty() {
            text
        } else {
            format!("{}; {text}", e.warning)
        };
    }
    Ok(p)
}
