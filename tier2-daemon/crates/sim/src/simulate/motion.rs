//! The motions `tier2 simulate --motion` runs: sim-bus' scripted motions with ground truth.

use sim_bus::calibration_poses::CalibrationPoses;
use sim_bus::hard_iron_turns::HardIronTurns;
use sim_bus::motions::{
    FastSequence, FullBodySequence, OverTheTop, StillPose, Yardstick, YardstickTest,
};
use sim_bus::truth::Motion;

/// A motion by name (`--motion`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MotionChoice {
    /// 64 s whole body: stand, walk with arm swing, arm raises, squat (9 sensors).
    Natural,
    /// 12 s throws, twists and kicks, segment rates up to ~860 °/s (9 sensors).
    Fast,
    /// Standing still (9 sensors).
    Still,
    /// One sensor swung through straight up, over and back (1 sensor).
    OverTheTop,
    /// Thesis sec. 5.2.2 pitch test on a yardstick (1 sensor).
    Yardstick,
    /// Thesis sec. 5.2.3 repeated heading sweeps, held level (1 sensor).
    HeadingSweeps,
    /// 34 s: the HMC6343 user calibration's two steady turns on a jig, roll then level (9 sensors).
    HardIronTurns,
    /// 71 s: 18 still poses on a jig, axis extremes and slanted, for tier2 calibrate (9 sensors).
    CalibrationPoses,
    /// 70 s: across the room and back three times, turning on the spot, feet on the floor (9 sensors).
    Walk,
    /// 53 s: N-pose, T-pose, a bow, arm and leg movements, for calibrating the body (9 sensors).
    BodyCalibration,
    /// 47 s: squats, arm raises, sitting down and standing up, feet on the floor (9 sensors).
    Exercises,
    /// Print the motions with what they are, and exit.
    List,
}

impl MotionChoice {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            MotionChoice::Natural => "natural",
            MotionChoice::Fast => "fast",
            MotionChoice::Still => "still",
            MotionChoice::OverTheTop => "over-the-top",
            MotionChoice::Yardstick => "yardstick",
            MotionChoice::HeadingSweeps => "heading-sweeps",
            MotionChoice::HardIronTurns => "hard-iron-turns",
            MotionChoice::CalibrationPoses => "calibration-poses",
            MotionChoice::Walk => "walk",
            MotionChoice::BodyCalibration => "body-calibration",
            MotionChoice::Exercises => "exercises",
            MotionChoice::List => "list",
        }
    }

    /// The motion script (`None` for [`MotionChoice::List`]).
    pub fn motion(self) -> Option<Box<dyn Motion>> {
        Some(match self {
            MotionChoice::Natural => Box::new(FullBodySequence::default()),
            MotionChoice::Fast => Box::new(FastSequence::default()),
            MotionChoice::Still => Box::new(StillPose::default()),
            MotionChoice::OverTheTop => Box::new(OverTheTop::default()),
            MotionChoice::Yardstick => Box::new(Yardstick::new(YardstickTest::PitchSweep)),
            MotionChoice::HeadingSweeps => Box::new(Yardstick::new(YardstickTest::HeadingSweeps)),
            MotionChoice::CalibrationPoses => Box::new(CalibrationPoses::default()),
            MotionChoice::HardIronTurns => Box::new(HardIronTurns::default()),
            MotionChoice::Walk => Box::new(sim_bus::walk::Walk::default()),
            MotionChoice::BodyCalibration => {
                Box::new(sim_bus::body_poses::BodyCalibrationPoses::default())
            }
            MotionChoice::Exercises => Box::new(sim_bus::exercises::Exercises::default()),
            MotionChoice::List => return None,
        })
    }

    /// True for the motions of a wearer in the whole garment (nine boards on a body, not on a
    /// jig or alone): the ones `tier2 simulate` sews on crooked and calibrates on the wearer.
    pub fn worn(self) -> bool {
        matches!(
            self,
            MotionChoice::Natural
                | MotionChoice::Fast
                | MotionChoice::Still
                | MotionChoice::Walk
                | MotionChoice::BodyCalibration
                | MotionChoice::Exercises
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn every_motion_is_named_as_clap_parses_it() {
        for m in MotionChoice::value_variants() {
            assert_eq!(MotionChoice::from_str(m.name(), false), Ok(*m));
            assert_eq!(m.motion().is_none(), *m == MotionChoice::List);
        }
    }
}
