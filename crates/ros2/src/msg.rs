//! The ROS 2 messages dmplab exchanges with robots and bags, as plain structs.
//!
//! Field order and types follow the `.msg` files of ROS 2 Jazzy and Kilted (identical for these
//! types): CDR has no field names, so the struct order *is* the wire format. Each type's
//! [`TypeDef`] mirrors the same declaration and yields its RIHS01 hash.
//!
//! - `builtin_interfaces`: [`Time`], [`Duration`]
//! - `std_msgs`: [`Header`], [`Float64MultiArray`], [`MultiArrayLayout`], [`MultiArrayDimension`],
//!   [`Empty`] (a simulator's `world/reset`)
//! - `sensor_msgs`: [`JointState`]
//! - `trajectory_msgs`: [`JointTrajectory`], [`JointTrajectoryPoint`]
//! - `geometry_msgs`: [`Point`], [`PointStamped`], [`Pose`], [`PoseStamped`], [`Quaternion`],
//!   [`Vector3`], [`Twist`], [`PoseWithCovariance`], [`TwistWithCovariance`]
//! - `nav_msgs`: [`Odometry`] (a simulator's or motion capture's measured ball)
//! - `rosgraph_msgs`: [`Clock`]

use crate::type_hash::{Element, FieldDef, FieldType, TypeDef};
use serde::{Deserialize, Serialize, de::DeserializeOwned};

/// A ROS 2 message type known to this crate.
pub trait Message: Serialize + DeserializeOwned + Clone + std::fmt::Debug + PartialEq {
    /// The type's declaration (interface name and fields), the source of its hash.
    const DEF: &'static TypeDef;
}

const fn field(name: &'static str, element: Element) -> FieldDef {
    FieldDef {
        name,
        ty: FieldType::single(element),
    }
}

const fn sequence(name: &'static str, element: Element) -> FieldDef {
    FieldDef {
        name,
        ty: FieldType::sequence(element),
    }
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch (or since the
/// simulation start, under `/clock`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch; saturates outside the range of `sec` (i32),
    /// as ROS 2 itself cannot represent such times.
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        match i32::try_from(sec) {
            Ok(sec) => Self { sec, nanosec },
            Err(_) if sec < 0 => Self {
                sec: i32::MIN,
                nanosec: 0,
            },
            Err(_) => Self {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
}

pub static TIME: TypeDef = TypeDef {
    name: "builtin_interfaces/msg/Time",
    fields: &[
        field("sec", Element::Int32),
        field("nanosec", Element::Uint32),
    ],
};

impl Message for Time {
    const DEF: &'static TypeDef = &TIME;
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

impl Duration {
    /// The duration of `seconds` (rounded to the nanosecond), saturating like [`Time::from_nanos`].
    pub fn from_secs_f64(seconds: f64) -> Self {
        let t = Time::from_nanos((seconds * 1e9).round() as i64);
        Self {
            sec: t.sec,
            nanosec: t.nanosec,
        }
    }

    pub fn as_secs_f64(self) -> f64 {
        (i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)) as f64 / 1e9
    }
}

pub static DURATION: TypeDef = TypeDef {
    name: "builtin_interfaces/msg/Duration",
    fields: &[
        field("sec", Element::Int32),
        field("nanosec", Element::Uint32),
    ],
};

impl Message for Duration {
    const DEF: &'static TypeDef = &DURATION;
}

/// `std_msgs/msg/Header`: when and in which frame the data was taken.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

pub static HEADER: TypeDef = TypeDef {
    name: "std_msgs/msg/Header",
    fields: &[
        field("stamp", Element::Nested(&TIME)),
        field("frame_id", Element::String),
    ],
};

impl Message for Header {
    const DEF: &'static TypeDef = &HEADER;
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}

pub static MULTI_ARRAY_DIMENSION: TypeDef = TypeDef {
    name: "std_msgs/msg/MultiArrayDimension",
    fields: &[
        field("label", Element::String),
        field("size", Element::Uint32),
        field("stride", Element::Uint32),
    ],
};

impl Message for MultiArrayDimension {
    const DEF: &'static TypeDef = &MULTI_ARRAY_DIMENSION;
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}

pub static MULTI_ARRAY_LAYOUT: TypeDef = TypeDef {
    name: "std_msgs/msg/MultiArrayLayout",
    fields: &[
        sequence("dim", Element::Nested(&MULTI_ARRAY_DIMENSION)),
        field("data_offset", Element::Uint32),
    ],
};

impl Message for MultiArrayLayout {
    const DEF: &'static TypeDef = &MULTI_ARRAY_LAYOUT;
}

/// `std_msgs/msg/Float64MultiArray`: what a ros2_control `forward_command_controller` takes,
/// one value per joint in the controller's joint order, with an empty layout.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}

pub static FLOAT64_MULTI_ARRAY: TypeDef = TypeDef {
    name: "std_msgs/msg/Float64MultiArray",
    fields: &[
        field("layout", Element::Nested(&MULTI_ARRAY_LAYOUT)),
        sequence("data", Element::Float64),
    ],
};

impl Message for Float64MultiArray {
    const DEF: &'static TypeDef = &FLOAT64_MULTI_ARRAY;
}

/// `sensor_msgs/msg/JointState`: named joints with position (rad or m), velocity and effort;
/// any of the three vectors may be empty.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

pub static JOINT_STATE: TypeDef = TypeDef {
    name: "sensor_msgs/msg/JointState",
    fields: &[
        field("header", Element::Nested(&HEADER)),
        sequence("name", Element::String),
        sequence("position", Element::Float64),
        sequence("velocity", Element::Float64),
        sequence("effort", Element::Float64),
    ],
};

impl Message for JointState {
    const DEF: &'static TypeDef = &JOINT_STATE;
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub effort: Vec<f64>,
    pub time_from_start: Duration,
}

pub static JOINT_TRAJECTORY_POINT: TypeDef = TypeDef {
    name: "trajectory_msgs/msg/JointTrajectoryPoint",
    fields: &[
        sequence("positions", Element::Float64),
        sequence("velocities", Element::Float64),
        sequence("accelerations", Element::Float64),
        sequence("effort", Element::Float64),
        field("time_from_start", Element::Nested(&DURATION)),
    ],
};

impl Message for JointTrajectoryPoint {
    const DEF: &'static TypeDef = &JOINT_TRAJECTORY_POINT;
}

/// `trajectory_msgs/msg/JointTrajectory`: what a ros2_control `joint_trajectory_controller`
/// takes on its `~/joint_trajectory` topic.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<JointTrajectoryPoint>,
}

pub static JOINT_TRAJECTORY: TypeDef = TypeDef {
    name: "trajectory_msgs/msg/JointTrajectory",
    fields: &[
        field("header", Element::Nested(&HEADER)),
        sequence("joint_names", Element::String),
        sequence("points", Element::Nested(&JOINT_TRAJECTORY_POINT)),
    ],
};

impl Message for JointTrajectory {
    const DEF: &'static TypeDef = &JOINT_TRAJECTORY;
}

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

pub static POINT: TypeDef = TypeDef {
    name: "geometry_msgs/msg/Point",
    fields: &[
        field("x", Element::Float64),
        field("y", Element::Float64),
        field("z", Element::Float64),
    ],
};

impl Message for Point {
    const DEF: &'static TypeDef = &POINT;
}

/// `geometry_msgs/msg/PointStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStamped {
    pub header: Header,
    pub point: Point,
}

pub static POINT_STAMPED: TypeDef = TypeDef {
    name: "geometry_msgs/msg/PointStamped",
    fields: &[
        field("header", Element::Nested(&HEADER)),
        field("point", Element::Nested(&POINT)),
    ],
};

impl Message for PointStamped {
    const DEF: &'static TypeDef = &POINT_STAMPED;
}

/// `geometry_msgs/msg/Quaternion`. The `.msg` default is the identity (`w = 1`); defaults are
/// not part of the wire or the hash, so [`Default`] here is the identity too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

pub static QUATERNION: TypeDef = TypeDef {
    name: "geometry_msgs/msg/Quaternion",
    fields: &[
        field("x", Element::Float64),
        field("y", Element::Float64),
        field("z", Element::Float64),
        field("w", Element::Float64),
    ],
};

impl Message for Quaternion {
    const DEF: &'static TypeDef = &QUATERNION;
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

pub static POSE: TypeDef = TypeDef {
    name: "geometry_msgs/msg/Pose",
    fields: &[
        field("position", Element::Nested(&POINT)),
        field("orientation", Element::Nested(&QUATERNION)),
    ],
};

impl Message for Pose {
    const DEF: &'static TypeDef = &POSE;
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

pub static POSE_STAMPED: TypeDef = TypeDef {
    name: "geometry_msgs/msg/PoseStamped",
    fields: &[
        field("header", Element::Nested(&HEADER)),
        field("pose", Element::Nested(&POSE)),
    ],
};

impl Message for PoseStamped {
    const DEF: &'static TypeDef = &POSE_STAMPED;
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

pub static VECTOR3: TypeDef = TypeDef {
    name: "geometry_msgs/msg/Vector3",
    fields: &[
        field("x", Element::Float64),
        field("y", Element::Float64),
        field("z", Element::Float64),
    ],
};

impl Message for Vector3 {
    const DEF: &'static TypeDef = &VECTOR3;
}

/// `geometry_msgs/msg/Twist`: linear (m/s) and angular (rad/s) velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

pub static TWIST: TypeDef = TypeDef {
    name: "geometry_msgs/msg/Twist",
    fields: &[
        field("linear", Element::Nested(&VECTOR3)),
        field("angular", Element::Nested(&VECTOR3)),
    ],
};

impl Message for Twist {
    const DEF: &'static TypeDef = &TWIST;
}

/// A row-major 6x6 covariance, `float64[36]`: a fixed-size CDR array (no length), written as
/// a tuple because serde derives arrays only up to 32 elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Serialize for Covariance {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64 values")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Covariance, A::Error> {
                let mut c = [0.0; 36];
                for (i, v) in c.iter_mut().enumerate() {
                    *v = a
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance(c))
            }
        }
        d.deserialize_tuple(36, Visit)
    }
}

const fn array(name: &'static str, element: Element, n: u64) -> FieldDef {
    FieldDef {
        name,
        ty: FieldType {
            element,
            container: crate::type_hash::Container::Array(n),
        },
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance,
}

pub static POSE_WITH_COVARIANCE: TypeDef = TypeDef {
    name: "geometry_msgs/msg/PoseWithCovariance",
    fields: &[
        field("pose", Element::Nested(&POSE)),
        array("covariance", Element::Float64, 36),
    ],
};

impl Message for PoseWithCovariance {
    const DEF: &'static TypeDef = &POSE_WITH_COVARIANCE;
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance,
}

pub static TWIST_WITH_COVARIANCE: TypeDef = TypeDef {
    name: "geometry_msgs/msg/TwistWithCovariance",
    fields: &[
        field("twist", Element::Nested(&TWIST)),
        array("covariance", Element::Float64, 36),
    ],
};

impl Message for TwistWithCovariance {
    const DEF: &'static TypeDef = &TWIST_WITH_COVARIANCE;
}

/// `nav_msgs/msg/Odometry`: a body's pose and twist (the simulator's ball at its release).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

pub static ODOMETRY: TypeDef = TypeDef {
    name: "nav_msgs/msg/Odometry",
    fields: &[
        field("header", Element::Nested(&HEADER)),
        field("child_frame_id", Element::String),
        field("pose", Element::Nested(&POSE_WITH_COVARIANCE)),
        field("twist", Element::Nested(&TWIST_WITH_COVARIANCE)),
    ],
};

impl Message for Odometry {
    const DEF: &'static TypeDef = &ODOMETRY;
}

/// `rosgraph_msgs/msg/Clock`: simulated time on `/clock`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

pub static CLOCK: TypeDef = TypeDef {
    name: "rosgraph_msgs/msg/Clock",
    fields: &[field("clock", Element::Nested(&TIME))],
};

impl Message for Clock {
    const DEF: &'static TypeDef = &CLOCK;
}

/// `std_msgs/msg/Empty`: no content. The IDL gives an empty structure one `uint8` member
/// (`structure_needs_at_least_one_member`), which is what goes on the wire and into the hash.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Empty {
    pub structure_needs_at_least_one_member: u8,
}

pub static EMPTY: TypeDef = TypeDef {
    name: "std_msgs/msg/Empty",
    fields: &[field("structure_needs_at_least_one_member", Element::Uint8)],
};

impl Message for Empty {
    const DEF: &'static TypeDef = &EMPTY;
}

/// Every type of this module, for tables and cross-checks.
pub static ALL: &[&TypeDef] = &[
    &TIME,
    &DURATION,
    &HEADER,
    &MULTI_ARRAY_DIMENSION,
    &MULTI_ARRAY_LAYOUT,
    &FLOAT64_MULTI_ARRAY,
    &JOINT_STATE,
    &JOINT_TRAJECTORY_POINT,
    &JOINT_TRAJECTORY,
    &POINT,
    &POINT_STAMPED,
    &QUATERNION,
    &POSE,
    &POSE_STAMPED,
    &VECTOR3,
    &TWIST,
    &POSE_WITH_COVARIANCE,
    &TWIST_WITH_COVARIANCE,
    &ODOMETRY,
    &CLOCK,
    &EMPTY,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_from_nanos_splits_negative_times_with_a_non_negative_nanosec() {
        assert_eq!(
            Time::from_nanos(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
        assert_eq!(Time::from_nanos(1_500_000_000).as_nanos(), 1_500_000_000);
        assert_eq!(Time::from_nanos(i64::MAX).sec, i32::MAX);
        assert_eq!(Time::from_nanos(i64::MIN).sec, i32::MIN);
    }

    #[test]
    fn duration_from_seconds_rounds_to_the_nanosecond() {
        let d = Duration::from_secs_f64(1.25);
        assert_eq!(
            d,
            Duration {
                sec: 1,
                nanosec: 250_000_000
            }
        );
        assert_eq!(d.as_secs_f64(), 1.25);
    }

    #[test]
    fn every_type_name_is_ascii_so_the_hash_json_needs_no_escaping() {
        for def in ALL {
            assert!(def.name.is_ascii(), "{}", def.name);
            assert!(def.fields.iter().all(|f| f.name.is_ascii()), "{}", def.name);
        }
    }

    /// The RIHS01 hashes of ROS 2 Jazzy (equal in Kilted for these types), as rosbags'
    /// `Typestore.hash_rihs01` computes them from the interface definitions it ships. The
    /// Python tests (tests/ros2) check the same against rosbags directly.
    #[test]
    fn type_hashes_equal_the_jazzy_interface_hashes() {
        let expected = [
            (
                &JOINT_STATE,
                "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
            ),
            (
                &FLOAT64_MULTI_ARRAY,
                "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
            ),
            (
                &JOINT_TRAJECTORY,
                "RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e",
            ),
            (
                &POSE_STAMPED,
                "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
            ),
            (
                &POINT_STAMPED,
                "RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897",
            ),
            (
                &ODOMETRY,
                "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
            ),
            (
                &TWIST_WITH_COVARIANCE,
                "RIHS01_49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18",
            ),
            (
                &CLOCK,
                "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
            ),
            (
                &EMPTY,
                "RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312",
            ),
        ];
        for (def, hash) in expected {
            assert_eq!(def.hash().to_string(), hash, "{}", def.name);
        }
    }
}
