//! The bounds on validating one policy, and the `dmplab agent|up` flags that set them.
//!
//! Like the size limits (`dmplab_common::Limits`), the bounds are one struct whose fields are
//! flags: `--max-tau`, `--min-omega`, `--max-omega`, `--max-validated-cycles`, `--max-ticks`,
//! `--validation-timeout` and `--max-validations-in-flight`. Each flag refuses a value that is
//! not positive (and finite); [`ValidationBounds::check`] refuses the same, and an omega band
//! whose minimum is above its maximum, for bounds built in code.

use std::time::Duration;

/// What validation accepts and how much work it may do for one policy, so that a hostile
/// policy is refused cheaply instead of holding the agent. Settable per agent
/// ([`AgentSettings::validation`](crate::robot::AgentSettings::validation)) and by the flags of
/// `dmplab agent` and `dmplab up`; the defaults ([`ValidationBounds::DEFAULT`]) are what a lab
/// running these robots would pick.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct ValidationBounds {
    /// Longest discrete movement accepted: tau at most this (s). Default 60 s.
    #[arg(long, value_name = "SECONDS", value_parser = positive_finite,
          default_value_t = ValidationBounds::DEFAULT.max_tau)]
    pub max_tau: f64,
    /// Slowest periodic frequency Omega accepted (rad/s). Default 0.1 rad/s (a 63 s period).
    #[arg(long, value_name = "RAD_PER_S", value_parser = positive_finite,
          default_value_t = ValidationBounds::DEFAULT.min_omega)]
    pub min_omega: f64,
    /// Fastest periodic frequency Omega accepted (rad/s). Default 200 rad/s (32 Hz).
    #[arg(long, value_name = "RAD_PER_S", value_parser = positive_finite,
          default_value_t = ValidationBounds::DEFAULT.max_omega)]
    pub max_omega: f64,
    /// Most periods of a periodic policy the rollout check integrates (the limit cycle repeats,
    /// so later periods repeat these). Default 4, the default number executed.
    #[arg(long, value_name = "PERIODS", value_parser = positive_finite,
          default_value_t = ValidationBounds::DEFAULT.max_validated_cycles)]
    pub max_validated_cycles: f64,
    /// Most servo ticks one integration of the validation may take (the approach move, the
    /// limit-cycle join, the rollout), checked before it starts. Default 300 000 (5 min at
    /// 1 kHz, a few hundred milliseconds of work).
    #[arg(long, value_name = "TICKS", value_parser = positive_count,
          default_value_t = ValidationBounds::DEFAULT.max_ticks)]
    pub max_ticks: usize,
    /// Wall time after which validation gives up and rejects the policy (s). Default 2 s.
    #[arg(long = "validation-timeout", value_name = "SECONDS", value_parser = positive_seconds,
          default_value = DEFAULT_TIMEOUT_SECONDS)]
    pub timeout: Duration,
    /// Most policies validated at once; a policy arriving when this many are in flight cancels
    /// the oldest (which the newcomer would preempt anyway). Default 2.
    #[arg(long = "max-validations-in-flight", value_name = "N", value_parser = positive_count,
          default_value_t = ValidationBounds::DEFAULT.max_in_flight)]
    pub max_in_flight: usize,
}

/// The default of `--validation-timeout`: [`ValidationBounds::DEFAULT`]'s timeout in seconds
/// (a `Duration` has no `Display` for clap to show and parse back).
const DEFAULT_TIMEOUT_SECONDS: &str = "2";

impl ValidationBounds {
    /// The defaults (also those of the flags).
    pub const DEFAULT: ValidationBounds = ValidationBounds {
        max_tau: 60.0,
        min_omega: 0.1,
        max_omega: 200.0,
        max_validated_cycles: 4.0,
        max_ticks: 300_000,
        timeout: Duration::from_secs(2),
        max_in_flight: 2,
    };

    /// Refuses bounds an agent cannot run with: a bound that is not positive and finite (a
    /// zero tick budget or timeout would reject every policy; NaN would accept every tau), or
    /// `min_omega` above `max_omega`. The agent checks its bounds when it starts.
    pub fn check(&self) -> Result<(), InvalidBounds> {
        for (name, value) in [
            ("max_tau", self.max_tau),
            ("min_omega", self.min_omega),
            ("max_omega", self.max_omega),
            ("max_validated_cycles", self.max_validated_cycles),
            ("timeout", self.timeout.as_secs_f64()),
        ] {
            if !is_positive_finite(value) {
                return Err(InvalidBounds::NotPositive { name, value });
            }
        }
        for (name, value) in [
            ("max_ticks", self.max_ticks),
            ("max_in_flight", self.max_in_flight),
        ] {
            if value == 0 {
                return Err(InvalidBounds::Zero { name });
            }
        }
        if self.min_omega > self.max_omega {
            return Err(InvalidBounds::OmegaBand {
                min: self.min_omega,
                max: self.max_omega,
            });
        }
        Ok(())
    }
}

impl Default for ValidationBounds {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Why [`ValidationBounds::check`] refused a set of bounds; names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidBounds {
    #[error("the validation bound {name} = {value} is not a positive finite number")]
    NotPositive { name: &'static str, value: f64 },
    #[error("the validation bound {name} is 0; it must be at least 1")]
    Zero { name: &'static str },
    #[error("the validation bound min_omega = {min} rad/s is above max_omega = {max} rad/s")]
    OmegaBand { min: f64, max: f64 },
}

fn is_positive_finite(value: f64) -> bool {
    value.is_finite() && value > 0.0
}

/// The value parser of the real-valued flags: a positive finite number.
fn positive_finite(text: &str) -> Result<f64, String> {
    let value: f64 = text.trim().parse().map_err(|e| format!("{e}"))?;
    if is_positive_finite(value) {
        Ok(value)
    } else {
        Err("not a positive finite number".into())
    }
}

/// The value parser of `--validation-timeout`: positive finite seconds.
fn positive_seconds(text: &str) -> Result<Duration, String> {
    positive_finite(text).and_then(|s| Duration::try_from_secs_f64(s).map_err(|e| format!("{e}")))
}

/// The value parser of the counting flags: at least 1.
fn positive_count(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        bounds: ValidationBounds,
    }

    fn parse(args: &[&str]) -> Result<ValidationBounds, clap::Error> {
        Cli::try_parse_from(std::iter::once("x").chain(args.iter().copied())).map(|c| c.bounds)
    }

    /// Without flags the bounds are [`ValidationBounds::DEFAULT`] (the timeout's default is
    /// spelled as text for clap, so this also keeps it equal to the constant).
    #[test]
    fn flag_defaults_are_the_documented_defaults() {
        assert_eq!(parse(&[]).unwrap(), ValidationBounds::DEFAULT);
        assert_eq!(ValidationBounds::DEFAULT.check(), Ok(()));
    }

    #[test]
    fn every_flag_sets_its_bound() {
        let b = parse(&[
            "--max-tau",
            "5",
            "--min-omega",
            "1.5",
            "--max-omega",
            "30",
            "--max-validated-cycles",
            "2",
            "--max-ticks",
            "1000",
            "--validation-timeout",
            "0.25",
            "--max-validations-in-flight",
            "3",
        ])
        .unwrap();
        assert_eq!(
            b,
            ValidationBounds {
                max_tau: 5.0,
                min_omega: 1.5,
                max_omega: 30.0,
                max_validated_cycles: 2.0,
                max_ticks: 1000,
                timeout: Duration::from_millis(250),
                max_in_flight: 3,
            }
        );
    }

    #[test]
    fn non_positive_or_non_finite_flag_values_are_refused_by_the_parser() {
        for (flag, value) in [
            ("--max-tau", "0"),
            ("--max-tau", "-1"),
            ("--max-tau", "inf"),
            ("--max-tau", "NaN"),
            ("--max-tau", "sixty"),
            ("--min-omega", "0"),
            ("--max-omega", "-200"),
            ("--max-validated-cycles", "inf"),
            ("--max-ticks", "0"),
            ("--max-ticks", "-5"),
            ("--validation-timeout", "0"),
            ("--validation-timeout", "1e300"),
            ("--max-validations-in-flight", "0"),
        ] {
            // `--flag=value`: a separate "-1" would be taken for an unknown flag.
            let arg = format!("{flag}={value}");
            let e = parse(&[&arg]).expect_err(&arg);
            assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{e}");
        }
    }

    /// The flags cannot see each other, so an omega band upside down parses; the check refuses
    /// it, naming both bounds.
    #[test]
    fn a_min_omega_above_max_omega_is_refused_by_the_check() {
        let b = parse(&["--min-omega", "10", "--max-omega", "5"]).unwrap();
        assert_eq!(
            b.check(),
            Err(InvalidBounds::OmegaBand {
                min: 10.0,
                max: 5.0
            })
        );
        let equal = parse(&["--min-omega", "5", "--max-omega", "5"]).unwrap();
        assert_eq!(equal.check(), Ok(()));
    }

    /// Bounds built in code get the same refusals as the flags.
    #[test]
    fn the_check_refuses_non_positive_non_finite_and_zero_bounds_naming_them() {
        let with = |f: fn(&mut ValidationBounds)| {
            let mut b = ValidationBounds::DEFAULT;
            f(&mut b);
            b.check()
        };
        assert!(matches!(
            with(|b| b.max_tau = f64::NAN),
            Err(InvalidBounds::NotPositive {
                name: "max_tau",
                ..
            })
        ));
        assert!(matches!(
            with(|b| b.min_omega = -0.1),
            Err(InvalidBounds::NotPositive {
                name: "min_omega",
                ..
            })
        ));
        assert!(matches!(
            with(|b| b.max_omega = f64::INFINITY),
            Err(InvalidBounds::NotPositive {
                name: "max_omega",
                ..
            })
        ));
        assert!(matches!(
            with(|b| b.max_validated_cycles = 0.0),
            Err(InvalidBounds::NotPositive {
                name: "max_validated_cycles",
                ..
            })
        ));
        assert!(matches!(
            with(|b| b.timeout = Duration::ZERO),
            Err(InvalidBounds::NotPositive {
                name: "timeout",
                ..
            })
        ));
        assert_eq!(
            with(|b| b.max_ticks = 0),
            Err(InvalidBounds::Zero { name: "max_ticks" })
        );
        assert_eq!(
            with(|b| b.max_in_flight = 0),
            Err(InvalidBounds::Zero {
                name: "max_in_flight"
            })
        );
    }
}
