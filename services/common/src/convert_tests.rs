//! Unit tests of [`super`]: the wire <-> math conversions.

use super::*;
use dmplab_proto::codec::{Format, decode, encode};

/// A library of nine 2-DOF reaches over a 1-D query, built in process as the generalizer
/// builds its task models.
fn reach_library() -> TaskLibrary {
    let examples = (0..9)
        .map(|k| {
            let q = 0.2 + 0.1 * k as f64;
            let times: Vec<f64> = (0..=100).map(|j| j as f64 * 0.01 * (1.0 + q)).collect();
            let mut positions = Vec::new();
            for &t in &times {
                for g in [q, q * q - 0.3] {
                    positions.push(dmp::minimum_jerk(0.1, g, 1.0 + q, t).0);
                }
            }
            Example {
                query: vec![q],
                trajectory: Trajectory::from_positions(times, 2, positions).unwrap(),
                periodic: None,
                extras: vec![],
            }
        })
        .collect();
    TaskLibrary::new(examples, LibraryConfig::discrete(20)).unwrap()
}

/// The goal model a policy carries, after the wire (both formats), evaluates to the same bits
/// as the library's own GPR mean.
#[test]
fn goal_model_from_the_wire_evaluates_bit_identically_to_predict_mean() {
    let library = reach_library();
    let wire = goal_model(&library);
    for format in [Format::Protobuf, Format::Json] {
        let received: v1::GoalModel = decode(format, &encode(format, &wire)).unwrap();
        let model = goal_model_from_wire(&received).unwrap();
        assert_eq!((model.len(), model.query_dim()), (2, 1));
        let mut goal = [0.0; 2];
        for q in [0.2, 0.37, 0.61, 1.0, 1.4] {
            model.predict_mean_into(&[q], &mut goal).unwrap();
            for (g, gp) in goal.iter().zip(library.gp().outputs()) {
                let expected = gp.predict_mean(&[q]).unwrap();
                assert_eq!(g.to_bits(), expected.to_bits(), "{format:?}, q = {q}");
            }
        }
    }
}

/// Bad goal models are rejected with INVALID_ARGUMENT, naming the field and what is wrong.
#[test]
fn bad_goal_models_are_invalid_arguments_with_their_field() {
    let good = goal_model(&reach_library());
    let check = |m: v1::GoalModel, field: &str, message: &str| {
        let e = goal_model_from_wire(&m).unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArgument as i32);
        assert_eq!((e.field.as_str(), e.message.as_str()), (field, message));
    };
    check(
        v1::GoalModel {
            query_dim: 2,
            ..good.clone()
        },
        "goal_model.training_queries",
        "9 training query values do not fill rows of 2",
    );
    check(
        v1::GoalModel {
            query_dim: 0,
            ..good.clone()
        },
        "goal_model.training_queries",
        "9 training query values do not fill rows of 0",
    );
    let mut short = good.clone();
    short.goals[1].weights.pop();
    check(
        short,
        "goal_model.goals",
        "goal output 1 does not match 9 queries of dimension 1",
    );
    let mut nan = good.clone();
    nan.goals[0].log_signal_sd = f64::NAN;
    check(
        nan,
        "goal_model.goals",
        "goal output 0 has a non-finite value",
    );
    let mut query = good.clone();
    query.training_queries[3] = f64::INFINITY;
    check(
        query,
        "goal_model.training_queries",
        "a training query is not finite",
    );
}
