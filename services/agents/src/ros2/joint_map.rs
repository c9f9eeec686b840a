//! The joint map: which joints the robot's controller drives, in the controller's order, and
//! which of dmplab's model joints each one is.
//!
//! A ros2_control `forward_command_controller` takes one value per joint in the order of its
//! `joints` parameter, and nothing on the wire says what that order is: sending joint A's
//! position to joint B is the one mistake the agent cannot detect. So the order is not guessed
//! from the model or from `/joint_states`; it is given in a file, one controller joint per line,
//! copied from the controller's YAML:
//!
//! ```text
//! # forward_position_controller joints, in order
//! pa10_s1 = S1      # robot joint name = dmplab model joint name
//! pa10_s2 = S2
//! pa10_s3 = S3
//! E1                # same name on both sides
//! ...
//! gripper_joint     # not a model joint: commanded to hold where it was at start
//! ```
//!
//! `#` starts a comment; blank lines are skipped. A joint named alone is the model joint of the
//! same name if the model has one, else a joint the agent holds. Every model joint must appear
//! ([`JointMap::resolve`]), every name at most once.

use std::path::Path;

/// One line of the map: the robot's joint name and, if it differs, the model's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapEntry {
    /// The name in the robot's `JointState`s and the controller's `joints`.
    pub robot: String,
    /// The dmplab model joint it is (`None`: the same name as `robot`, if the model has it).
    pub model: Option<String>,
}

/// The controller's joints in its order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointMap {
    pub entries: Vec<MapEntry>,
}

/// A joint map that cannot be used, with the line it is on (1-based; 0 for the whole file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("joint map{}: {reason}", if *line > 0 { format!(" line {line}") } else { String::new() })]
pub struct JointMapError {
    pub line: usize,
    pub reason: String,
}

fn error(line: usize, reason: impl Into<String>) -> JointMapError {
    JointMapError {
        line,
        reason: reason.into(),
    }
}

/// A joint name as ros2_control and URDF accept it here: non-empty, printable, no whitespace
/// and none of the map's own syntax (`=`, `#`).
fn check_name(line: usize, name: &str) -> Result<(), JointMapError> {
    if name.is_empty() {
        return Err(error(line, "empty joint name"));
    }
    if name.len() > 256 {
        return Err(error(line, format!("joint name of {} bytes", name.len())));
    }
    if name
        .chars()
        .any(|c| c.is_whitespace() || c.is_control() || c == '=' || c == '#')
    {
        return Err(error(line, format!("invalid joint name {name:?}")));
    }
    Ok(())
}

/// The most lines a joint map may have (a humanoid has a few dozen joints).
pub const MAX_JOINTS: usize = 1024;

/// How the map ties the model to the robot, checked against the model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resolved {
    /// The robot's name of every model joint, in model order.
    pub robot_names: Vec<String>,
    /// The controller's joints (robot names), in controller order.
    pub controller: Vec<String>,
    /// For each controller joint, the model joint it is, or `None` for a joint the agent holds.
    pub model_index: Vec<Option<usize>>,
}

impl JointMap {
    /// Parses the text of a map file.
    pub fn parse(text: &str) -> Result<Self, JointMapError> {
        let mut entries: Vec<MapEntry> = Vec::new();
        for (n, raw) in text.lines().enumerate() {
            let line = n + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let entry = match content.split_once('=') {
                Some((robot, model)) => {
                    let (robot, model) = (robot.trim(), model.trim());
                    check_name(line, robot)?;
                    check_name(line, model)?;
                    MapEntry {
                        robot: robot.into(),
                        model: Some(model.into()),
                    }
                }
                None => {
                    check_name(line, content)?;
                    MapEntry {
                        robot: content.into(),
                        model: None,
                    }
                }
            };
            if entries.iter().any(|e| e.robot == entry.robot) {
                return Err(error(line, format!("joint {:?} listed twice", entry.robot)));
            }
            if entries.len() == MAX_JOINTS {
                return Err(error(line, format!("more than {MAX_JOINTS} joints")));
            }
            entries.push(entry);
        }
        if entries.is_empty() {
            return Err(error(0, "no joints"));
        }
        Ok(Self { entries })
    }

    /// Reads and parses a map file.
    pub fn read(path: &Path) -> Result<Self, JointMapError> {
        let meta =
            std::fs::metadata(path).map_err(|e| error(0, format!("{}: {e}", path.display())))?;
        if meta.len() > 1 << 20 {
            return Err(error(0, format!("{} is over 1 MiB", path.display())));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| error(0, format!("{}: {e}", path.display())))?;
        Self::parse(&text)
    }

    /// The map for a robot whose joints carry the model's names, in model order.
    pub fn identity(model: &[&str]) -> Self {
        Self {
            entries: model
                .iter()
                .map(|m| MapEntry {
                    robot: (*m).to_string(),
                    model: None,
                })
                .collect(),
        }
    }

    /// Ties the map to the model's joints: every model joint must be a controller joint (the
    /// agent commands every joint of its model), no model joint twice.
    pub fn resolve(&self, model: &[&str]) -> Result<Resolved, JointMapError> {
        let mut robot_names: Vec<Option<String>> = vec![None; model.len()];
        let mut model_index = Vec::with_capacity(self.entries.len());
        for e in &self.entries {
            let index = match &e.model {
                Some(m) => Some(model.iter().position(|n| n == m).ok_or_else(|| {
                    error(
                        0,
                        format!(
                            "{:?} maps to model joint {m:?}, which the model does not have (model joints: {})",
                            e.robot,
                            model.join(", ")
                        ),
                    )
                })?),
                None => model.iter().position(|n| *n == e.robot),
            };
            if let Some(i) = index {
                if let Some(other) = &robot_names[i] {
                    return Err(error(
                        0,
                        format!(
                            "model joint {} is both {other:?} and {:?}",
                            model[i], e.robot
                        ),
                    ));
                }
                robot_names[i] = Some(e.robot.clone());
            }
            model_index.push(index);
        }
        let missing: Vec<&str> = model
            .iter()
            .zip(&robot_names)
            .filter(|(_, r)| r.is_none())
            .map(|(m, _)| *m)
            .collect();
        if !missing.is_empty() {
            return Err(error(
                0,
                format!(
                    "model joints {} are not in the joint map (the agent commands every model joint)",
                    missing.join(", ")
                ),
            ));
        }
        Ok(Resolved {
            robot_names: robot_names.into_iter().flatten().collect(),
            controller: self.entries.iter().map(|e| e.robot.clone()).collect(),
            model_index,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_with_aliases_comments_and_held_joints_resolves_in_controller_order() {
        let map = JointMap::parse(
            "# controller order\n\nr2 = B   # second model joint first\nA\n  gripper \n",
        )
        .unwrap();
        let r = map.resolve(&["A", "B"]).unwrap();
        assert_eq!(r.controller, ["r2", "A", "gripper"]);
        assert_eq!(r.model_index, [Some(1), Some(0), None]);
        assert_eq!(r.robot_names, ["A", "r2"]);
    }

    #[test]
    fn bad_maps_are_refused_with_their_line() {
        let e = JointMap::parse("a\nb c\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert_eq!(JointMap::parse("a\na\n").unwrap_err().line, 2);
        assert_eq!(JointMap::parse("a = \n").unwrap_err().line, 1);
        assert_eq!(JointMap::parse("# only a comment\n").unwrap_err().line, 0);
        let e = JointMap::parse("x = Z\n")
            .unwrap()
            .resolve(&["A"])
            .unwrap_err();
        assert!(e.reason.contains("\"Z\""), "{e}");
        let e = JointMap::parse("x = A\ny = A\n")
            .unwrap()
            .resolve(&["A"])
            .unwrap_err();
        assert!(e.reason.contains("both"), "{e}");
        let e = JointMap::parse("A\n")
            .unwrap()
            .resolve(&["A", "B"])
            .unwrap_err();
        assert!(e.reason.contains("model joints B"), "{e}");
    }
}
