//! Recorded messages back into the reader's values, through the message types they were
//! written with ([`crate::messages`], [`crate::scene`]): nothing is trusted, so a message that
//! does not parse, or whose values are not what its channel carries, gives `None`.

use std::collections::BTreeMap;

use nalgebra::{Quaternion, UnitQuaternion};
use protocol::{Packet, SensorId};

use super::track::{AlignmentChange, OrientationSample, SceneFrame};
use crate::messages::{
    unbase64, BodyCalibrationMsg, OrientationMsg, PacketMsg, Quat, RawChunkMsg, Time, Vec3,
};
use crate::scene::SceneUpdate;

fn quat(q: &Quat) -> Option<UnitQuaternion<f32>> {
    let v = Quaternion::new(q.w, q.x, q.y, q.z);
    let n = v.norm();
    (n.is_finite() && n > 1e-6).then(|| UnitQuaternion::from_quaternion(v))
}

fn v3(v: &Vec3) -> [f32; 3] {
    [v.x, v.y, v.z]
}

fn ns(t: &Time) -> Option<u64> {
    (t.nsec < 1_000_000_000).then(|| u64::from(t.sec) * 1_000_000_000 + u64::from(t.nsec))
}

/// An `etextile.BodyCalibration`; `None` if it is not one (a quaternion zero or not finite, a
/// sensor id past 15 or named twice, `nsec` not below 10⁹).
pub fn body_calibration(data: &[u8]) -> Option<AlignmentChange> {
    let c: BodyCalibrationMsg = serde_json::from_slice(data).ok()?;
    let mut sensors = BTreeMap::new();
    for s in &c.sensors {
        SensorId::new(s.sensor)?;
        if sensors
            .insert(s.sensor, quat(&s.board_to_segment)?)
            .is_some()
        {
            return None;
        }
    }
    Some(AlignmentChange {
        t_ns: ns(&c.taken_at)?,
        source: c.source,
        stage: c.stage,
        sensors,
    })
}

/// An `etextile.Orientation` of sensor `id` (`truth`: a simulation's ground truth), at its
/// own `timestamp` — the estimate's acquisition time; the message's log time is when it was
/// written, up to a garment tick or two later —, with its segment name; `None` if it is not
/// one (its quaternion zero or not finite, its time no time, or the sensor or filter it names
/// not the channel's).
pub fn orientation(id: u8, truth: bool, data: &[u8]) -> Option<(String, OrientationSample)> {
    let o: OrientationMsg = serde_json::from_slice(data).ok()?;
    if o.sensor != id || (o.filter == "truth") != truth {
        return None;
    }
    let board = quat(&o.orientation)?;
    Some((
        o.segment.into_owned(),
        OrientationSample {
            t_ns: ns(&o.timestamp)?,
            board,
            limb: v3(&o.limb),
        },
    ))
}

/// An `etextile.Packet` back into the packet it was recorded from ([`PacketMsg::packet`]).
pub fn packet(data: &[u8]) -> Option<Packet> {
    serde_json::from_slice::<PacketMsg>(data).ok()?.packet()
}

/// An `etextile.RawChunk`: its source index and bytes.
pub fn raw(data: &[u8]) -> Option<(usize, Vec<u8>)> {
    let r: RawChunkMsg = serde_json::from_slice(data).ok()?;
    Some((r.source, unbase64(&r.data)?))
}

/// A `foxglove.SceneUpdate` of the stick figure, at its entity's `timestamp` (the figure's
/// acquisition time). `Err(())`: not a scene update, or its time no time; `Ok(None)`: one
/// without the figure (no entity or no torso box).
#[allow(clippy::result_unit_err)]
pub fn scene(data: &[u8]) -> Result<Option<SceneFrame>, ()> {
    let s: SceneUpdate = serde_json::from_slice(data).map_err(|_| ())?;
    let Some(entity) = s.entities.first() else {
        return Ok(None);
    };
    let t_ns = ns(&entity.timestamp).ok_or(())?;
    Ok(s.figure(t_ns))
}
