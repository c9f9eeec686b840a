"""The Rust crate's type hashes and DDS names against rosbags' type stores (Jazzy and Kilted)."""

from dmplab_sim import rmw_zenoh_wire as wire

# Every type the brief names: the crate must cover all of them.
TYPES = [
    "builtin_interfaces/msg/Time",
    "builtin_interfaces/msg/Duration",
    "std_msgs/msg/Header",
    "std_msgs/msg/Float64MultiArray",
    "std_msgs/msg/MultiArrayLayout",
    "std_msgs/msg/MultiArrayDimension",
    "std_msgs/msg/Empty",
    "sensor_msgs/msg/JointState",
    "trajectory_msgs/msg/JointTrajectory",
    "trajectory_msgs/msg/JointTrajectoryPoint",
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/PointStamped",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/PoseWithCovariance",
    "geometry_msgs/msg/TwistWithCovariance",
    "nav_msgs/msg/Odometry",
    "rosgraph_msgs/msg/Clock",
]


def test_the_crate_covers_every_type(probe):
    assert sorted(probe.json_lines("types")[0]) == sorted(TYPES)


def test_rihs01_hashes_equal_rosbags_hash_rihs01(probe, typestore):
    types = probe.json_lines("types")[0]
    for name in TYPES:
        assert types[name]["hash"] == typestore.hash_rihs01(name), name


def test_dds_names_follow_the_rosidl_convention(probe):
    types = probe.json_lines("types")[0]
    for name in TYPES:
        assert types[name]["dds"] == wire.dds_type_name(name), name
