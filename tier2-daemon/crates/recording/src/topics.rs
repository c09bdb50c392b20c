//! Every recorded topic by name, with the schema its messages carry: the one place the list
//! of topics is written. A new topic is a name here and its message type in [`crate::messages`].

/// Raw bridge bytes.
pub const RAW: &str = "/raw";
/// The stick figure (foxglove.SceneUpdate).
pub const BODY_SCENE: &str = "/body/scene";
/// One frame per segment (foxglove.FrameTransforms).
pub const BODY_TF: &str = "/body/tf";
/// Counters.
pub const DIAGNOSTICS: &str = "/diagnostics";
/// ISB joint angles and the pelvis (etextile.JointAngles).
pub const JOINT_ANGLES: &str = "/body/joint_angles";
/// The boards' alignment to their segments: at the start, at each re-take, every 2 s.
pub const BODY_CALIBRATION: &str = "/body/calibration";
/// Ground-truth joint angles (simulation).
pub const TRUTH_JOINT_ANGLES: &str = "/truth/body/joint_angles";
/// Ground-truth stick figure (simulation).
pub const TRUTH_SCENE: &str = "/truth/body/scene";
/// Ground-truth frames (simulation).
pub const TRUTH_TF: &str = "/truth/body/tf";

/// Decoded packets of one sensor.
pub fn packet(sensor: u8) -> String {
    format!("/sensor/{sensor}/packet")
}

/// Orientation of one sensor.
pub fn orientation(sensor: u8) -> String {
    format!("/sensor/{sensor}/orientation")
}

/// Ground-truth orientation of one sensor's segment (simulation).
pub fn truth_orientation(sensor: u8) -> String {
    format!("/truth/sensor/{sensor}/orientation")
}
