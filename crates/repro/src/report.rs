//! The result of an experiment: the machine-readable output contract of `dmplab repro --json`.
//!
//! One JSON object per run:
//! `{"experiment", "settings", "cells": [{"metric", "area", "integrator", "grid_cm", "variant",
//! "paper", "measured", ...}], "figures", "notes"}`. Fields that do not apply to a cell are
//! `null`; a few experiments add keys to their cells (`a_m` for the figure-8 amplitude, `c` for
//! a bandwidth, `example` for the single-DMP study).

use serde::{Deserialize, Serialize};

/// Training area of Fig. 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Area {
    Full,
    Inner,
}

impl Area {
    pub const BOTH: [Area; 2] = [Area::Full, Area::Inner];

    pub fn name(self) -> &'static str {
        match self {
            Area::Full => "full",
            Area::Inner => "inner",
        }
    }
}

/// The integrators of the reproduction: Table III compares ABM and Euler, the one-shot study
/// all three.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Abm,
    Euler,
    Rk4,
}

impl Method {
    pub fn integrator(self) -> dmp::Integrator {
        match self {
            Method::Abm => dmp::Integrator::Abm4,
            Method::Euler => dmp::Integrator::Euler,
            Method::Rk4 => dmp::Integrator::Rk4,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Abm => "abm",
            Method::Euler => "euler",
            Method::Rk4 => "rk4",
        }
    }
}

/// One number of a table: ours, and the paper's where it has one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub experiment: String,
    pub metric: String,
    pub area: Option<Area>,
    pub integrator: Option<Method>,
    pub grid_cm: Option<f64>,
    pub variant: Option<String>,
    pub paper: Option<f64>,
    pub measured: f64,
    /// Figure-8 amplitude A (m) of a per-amplitude cell.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_m: Option<f64>,
    /// Bandwidth c of a validation-curve point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// Single-DMP study: which example the DMP was trained on ("central" or "nearest").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub example: Option<String>,
    /// Bandwidth study: which library ("throwing" or "reaching").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<String>,
    /// Bandwidth study: the validation metric a best or locally minimal c refers to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub criterion: Option<String>,
}

impl Cell {
    /// A cell with only the metric and the values set.
    pub fn new(experiment: &str, metric: &str, paper: Option<f64>, measured: f64) -> Self {
        Self {
            experiment: experiment.to_string(),
            metric: metric.to_string(),
            area: None,
            integrator: None,
            grid_cm: None,
            variant: None,
            paper,
            measured,
            a_m: None,
            c: None,
            example: None,
            study: None,
            criterion: None,
        }
    }

    pub fn area(mut self, area: Area) -> Self {
        self.area = Some(area);
        self
    }

    pub fn integrator(mut self, m: Method) -> Self {
        self.integrator = Some(m);
        self
    }

    pub fn grid(mut self, grid_cm: f64) -> Self {
        self.grid_cm = Some(grid_cm);
        self
    }

    pub fn variant(mut self, v: dmp::Variant) -> Self {
        self.variant = Some(v.name().to_string());
        self
    }

    pub fn amplitude(mut self, a: f64) -> Self {
        self.a_m = Some(a);
        self
    }

    pub fn bandwidth(mut self, c: f64) -> Self {
        self.c = Some(c);
        self
    }

    pub fn example(mut self, e: &str) -> Self {
        self.example = Some(e.to_string());
        self
    }

    pub fn study(mut self, s: &str) -> Self {
        self.study = Some(s.to_string());
        self
    }

    pub fn criterion(mut self, m: &str) -> Self {
        self.criterion = Some(m.to_string());
        self
    }
}

/// What one experiment (or `all`) produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub experiment: String,
    pub settings: serde_json::Value,
    pub cells: Vec<Cell>,
    pub figures: Vec<String>,
    /// Findings in words (chosen bandwidth, local minima, ...).
    #[serde(default)]
    pub notes: Vec<String>,
}

impl Report {
    /// The first cell matching every given key (`None` keys match anything).
    pub fn find(&self, metric: &str, filter: &CellFilter) -> Option<&Cell> {
        self.cells
            .iter()
            .find(|c| c.metric == metric && filter.matches(c))
    }

    /// Merges several reports into the report of `dmplab repro all`.
    pub fn merge(reports: Vec<Report>) -> Report {
        let mut settings = serde_json::Map::new();
        let mut all = Report {
            experiment: "all".into(),
            settings: serde_json::Value::Null,
            cells: vec![],
            figures: vec![],
            notes: vec![],
        };
        for r in reports {
            settings.insert(r.experiment.clone(), r.settings);
            all.cells.extend(r.cells);
            all.figures.extend(r.figures);
            all.notes.extend(
                r.notes
                    .into_iter()
                    .map(|n| format!("{}: {n}", r.experiment)),
            );
        }
        all.settings = serde_json::Value::Object(settings);
        all
    }

    /// Parses the JSON of `dmplab repro --json`.
    pub fn from_json(text: &str) -> serde_json::Result<Report> {
        serde_json::from_str(text)
    }

    pub fn to_json(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(self)
    }
}

/// Selects cells by their keys.
#[derive(Debug, Clone, Default)]
pub struct CellFilter {
    pub experiment: Option<String>,
    pub area: Option<Area>,
    pub integrator: Option<Method>,
    pub grid_cm: Option<f64>,
    pub variant: Option<dmp::Variant>,
    pub example: Option<String>,
}

impl CellFilter {
    pub fn matches(&self, c: &Cell) -> bool {
        self.experiment.as_ref().is_none_or(|e| *e == c.experiment)
            && self.area.is_none_or(|a| c.area == Some(a))
            && self.integrator.is_none_or(|m| c.integrator == Some(m))
            && self
                .grid_cm
                .is_none_or(|g| c.grid_cm.is_some_and(|x| (x - g).abs() < 1e-9))
            && self
                .variant
                .is_none_or(|v| c.variant.as_deref() == Some(v.name()))
            && self
                .example
                .as_ref()
                .is_none_or(|e| c.example.as_deref() == Some(e.as_str()))
    }
}
