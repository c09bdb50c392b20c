//! `tier2 decode FILE|-`: every frame of a raw capture as a readable line (or a JSON line),
//! then the decoder's counters. A bring-up tool for a new board.

use std::io::{Read, Write};

use anyhow::{Context, Result};
use protocol::{Decoder, Packet};

use tier2_recording::messages::{frame_name, PacketMsg};

/// Decode `input` and write lines to `out`; counters go to `out` too, after the frames.
pub fn decode(input: &mut dyn Read, out: &mut dyn Write, json: bool) -> Result<()> {
    let mut decoder = Decoder::new();
    let mut buf = vec![0u8; 64 * 1024];
    let mut frames = 0u64;
    loop {
        let n = match input.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e).context("cannot read the capture"),
        };
        for item in decoder.feed(&buf[..n]) {
            frames += 1;
            match item {
                Ok(packet) => {
                    if json {
                        serde_json::to_writer(&mut *out, &PacketMsg::new(0, &packet))?;
                        writeln!(out)?;
                    } else {
                        writeln!(out, "{}", describe(&packet))?;
                    }
                }
                Err(e) => {
                    if json {
                        let line =
                            serde_json::json!({"error": e.error.to_string(), "offset": e.offset});
                        writeln!(out, "{line}")?;
                    } else {
                        writeln!(out, "error: {e}")?;
                    }
                }
            }
        }
    }
    if let Some(e) = decoder.finish() {
        frames += 1;
        if json {
            let line = serde_json::json!({"error": e.error.to_string(), "offset": e.offset});
            writeln!(out, "{line}")?;
        } else {
            writeln!(out, "error: {e}")?;
        }
    }
    let s = decoder.stats();
    if json {
        let sensors: Vec<_> = s
            .sensors
            .iter()
            .enumerate()
            .filter(|(_, c)| c.packets + c.announces > 0)
            .map(|(id, c)| {
                serde_json::json!({"sensor": id, "packets": c.packets, "lost": c.lost,
                    "duplicates": c.duplicates, "announces": c.announces})
            })
            .collect();
        let line = serde_json::json!({"counters": {
            "bytes_received": s.bytes_received, "frames_accepted": s.frames_accepted,
            "frames_rejected": s.frames_rejected(), "bytes_discarded": s.bytes_discarded,
            "crc_errors": s.crc_errors, "cobs_errors": s.cobs_errors,
            "oversize_frames": s.oversize_frames, "version_errors": s.version_errors,
            "length_errors": s.length_errors, "field_errors": s.field_errors,
            "lost_packets": s.lost_packets(), "sensors": sensors}});
        writeln!(out, "{line}")?;
    } else {
        writeln!(out, "--")?;
        writeln!(
            out,
            "{} bytes, {frames} frames: {} accepted, {} rejected ({} CRC, {} COBS, {} oversize, \
             {} version, {} length, {} field), {} bytes discarded, {} packets lost",
            s.bytes_received,
            s.frames_accepted,
            s.frames_rejected(),
            s.crc_errors,
            s.cobs_errors,
            s.oversize_frames,
            s.version_errors,
            s.length_errors,
            s.field_errors,
            s.bytes_discarded,
            s.lost_packets()
        )?;
        for (id, c) in s.sensors.iter().enumerate() {
            if c.packets + c.announces > 0 {
                writeln!(
                    out,
                    "sensor {id:>2}: {} packets, {} lost, {} duplicates, {} announces",
                    c.packets, c.lost, c.duplicates, c.announces
                )?;
            }
        }
    }
    Ok(())
}

/// One readable line for a packet.
pub fn describe(packet: &Packet) -> String {
    let h = packet.header();
    let mut flags = String::new();
    let f = &h.faults;
    for (on, name) in [
        (f.accel, " FAULT:accel"),
        (f.gyro_a, " FAULT:gyro_a"),
        (f.gyro_b, " FAULT:gyro_b"),
        (f.compass, " FAULT:compass"),
    ] {
        if on {
            flags.push_str(name);
        }
    }
    let s = &h.saturation;
    for (on, name) in [
        (s.a_x, " 1x:a_x"),
        (s.a_z, " 1x:a_z"),
        (s.b_y, " 1x:b_y"),
        (s.b_z, " 1x:b_z"),
    ] {
        if on {
            flags.push_str(name);
        }
    }
    let head = format!(
        "sensor {:>2} seq {:>3} {:<13}",
        h.sensor.get(),
        h.seq,
        frame_name(h.compass_frame)
    );
    match packet {
        Packet::Half(p) => format!(
            "{head} half accel {:>5} {:>5} {:>5} gyro {:>4} {:>4} {:>4} {:>4}{flags}",
            p.accel.x, p.accel.y, p.accel.z, p.gyro.a_x, p.gyro.a_z, p.gyro.b_y, p.gyro.b_z
        ),
        Packet::Full(p) => format!(
            "{head} full accel {:>5} {:>5} {:>5} gyro {:>4} {:>4} {:>4} {:>4} compass {:>6.1} \
             {:>6.1} {:>6.1} vref{:?} {}{flags}",
            p.accel.x,
            p.accel.y,
            p.accel.z,
            p.gyro.a_x,
            p.gyro.a_z,
            p.gyro.b_y,
            p.gyro.b_z,
            f64::from(p.compass.heading) / 10.0,
            f64::from(p.compass.pitch) / 10.0,
            f64::from(p.compass.roll) / 10.0,
            p.vref.chip,
            p.vref.counts
        ),
        Packet::Announce(p) => {
            let a = &p.announce;
            format!(
                "{head} announce protocol {} firmware {}.{}.{} {} Hz compass every {} accel {:?}{} \
                 gyro {:?} adc {} mV vref {} {} announce every {}{flags}",
                a.protocol_version,
                a.firmware.major,
                a.firmware.minor,
                a.firmware.patch,
                a.sample_rate_hz,
                a.compass_every,
                a.accel_range,
                if a.accel_full_resolution { " full-res" } else { "" },
                a.gyro_mode,
                a.adc_reference_mv,
                a.vref_a,
                a.vref_b,
                a.announce_every
            )
        }
    }
}
