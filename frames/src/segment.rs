//! The garment's nine segments and the stick figure's joints: the identities the simulated
//! world (sim-bus) and the estimator (fusion) both index by. Segment frames: `docs/frames.md`.

/// How many segments the garment has.
pub const SEGMENT_COUNT: usize = 9;

/// One value per segment, indexed by [`Segment::index`].
pub type PerSegment<T> = [T; SEGMENT_COUNT];

/// One of the garment's nine segments (board index = segment index in simulation and in the default suit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Segment {
    /// Torso (the box).
    Torso = 0,
    /// Left upper arm.
    LeftUpperArm = 1,
    /// Left forearm.
    LeftForearm = 2,
    /// Right upper arm.
    RightUpperArm = 3,
    /// Right forearm.
    RightForearm = 4,
    /// Left thigh.
    LeftThigh = 5,
    /// Left shin.
    LeftShin = 6,
    /// Right thigh.
    RightThigh = 7,
    /// Right shin.
    RightShin = 8,
}

impl Segment {
    /// All nine, torso first, each limb after its parent.
    pub const ALL: PerSegment<Segment> = [
        Segment::Torso,
        Segment::LeftUpperArm,
        Segment::LeftForearm,
        Segment::RightUpperArm,
        Segment::RightForearm,
        Segment::LeftThigh,
        Segment::LeftShin,
        Segment::RightThigh,
        Segment::RightShin,
    ];

    /// Index 0..9.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The segment with this index, if there is one.
    pub fn from_index(i: usize) -> Option<Segment> {
        Segment::ALL.get(i).copied()
    }

    /// Its snake-case name, as `suit.toml`, the recordings and the exports write it.
    pub const fn name(self) -> &'static str {
        match self {
            Segment::Torso => "torso",
            Segment::LeftUpperArm => "left_upper_arm",
            Segment::LeftForearm => "left_forearm",
            Segment::RightUpperArm => "right_upper_arm",
            Segment::RightForearm => "right_forearm",
            Segment::LeftThigh => "left_thigh",
            Segment::LeftShin => "left_shin",
            Segment::RightThigh => "right_thigh",
            Segment::RightShin => "right_shin",
        }
    }

    /// The segment of a [`Segment::name`].
    pub fn from_name(name: &str) -> Option<Segment> {
        Segment::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The segment this one hangs from (`None` for the torso, the root).
    pub const fn parent(self) -> Option<Segment> {
        match self {
            Segment::Torso => None,
            Segment::LeftForearm => Some(Segment::LeftUpperArm),
            Segment::RightForearm => Some(Segment::RightUpperArm),
            Segment::LeftShin => Some(Segment::LeftThigh),
            Segment::RightShin => Some(Segment::RightThigh),
            _ => Some(Segment::Torso),
        }
    }

    /// The joint the segment starts at and the joint it ends at (`None` for the torso).
    pub const fn joints(self) -> Option<(Joint, Joint)> {
        Some(match self {
            Segment::Torso => return None,
            Segment::LeftUpperArm => (Joint::LeftShoulder, Joint::LeftElbow),
            Segment::LeftForearm => (Joint::LeftElbow, Joint::LeftWrist),
            Segment::RightUpperArm => (Joint::RightShoulder, Joint::RightElbow),
            Segment::RightForearm => (Joint::RightElbow, Joint::RightWrist),
            Segment::LeftThigh => (Joint::LeftHip, Joint::LeftKnee),
            Segment::LeftShin => (Joint::LeftKnee, Joint::LeftAnkle),
            Segment::RightThigh => (Joint::RightHip, Joint::RightKnee),
            Segment::RightShin => (Joint::RightKnee, Joint::RightAnkle),
        })
    }
}

/// The figure's joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Joint {
    /// Top centre of the torso box.
    Neck = 0,
    /// Bottom centre of the torso box.
    Pelvis,
    /// Left shoulder.
    LeftShoulder,
    /// Left elbow.
    LeftElbow,
    /// Left wrist.
    LeftWrist,
    /// Right shoulder.
    RightShoulder,
    /// Right elbow.
    RightElbow,
    /// Right wrist.
    RightWrist,
    /// Left hip.
    LeftHip,
    /// Left knee.
    LeftKnee,
    /// Left ankle.
    LeftAnkle,
    /// Right hip.
    RightHip,
    /// Right knee.
    RightKnee,
    /// Right ankle.
    RightAnkle,
}

/// Number of [`Joint`]s.
pub const JOINT_COUNT: usize = 14;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Segment::ALL {
            assert_eq!(Segment::from_name(s.name()), Some(s));
        }
        assert_eq!(Segment::from_name("tail"), None);
    }
}
