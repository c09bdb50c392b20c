//! The firmware's current-part drivers and chip detection against sim-bus's register models
//! (issue 29): `firmware_tier1::{lsm6dsox, mmc5983ma, detect}` on a simulated board fitted with
//! `ChipSet::Lsm6dsoxMmc5983ma`, and detection on a thesis board. Both sides were written from
//! the same datasheet facts; this checks they agree on the transactions, not that the facts are
//! right (`docs/hardware.md`, "What is unverified").

use firmware_tier1::detect::{detect, ChipSet as Found, Presence};
use firmware_tier1::lsm6dsox::{self, Lsm6dsox};
use firmware_tier1::mmc5983ma::{self, Mmc5983ma};
use sim_bus::math::Vec3;
use sim_bus::motions::StillPose;
use sim_bus::{ChipSet, Garment, GarmentConfig};

const MS: u64 = 1_000_000;

fn garment(ideal: bool) -> Garment<StillPose, 2> {
    let mut cfg = GarmentConfig::<2>::new(29);
    cfg.boards[1].chips = ChipSet::Lsm6dsoxMmc5983ma;
    if ideal {
        cfg = cfg.ideal();
    }
    Garment::new(StillPose::default(), cfg)
}

#[test]
fn detection_finds_each_boards_chip_set() {
    let g = garment(false);
    let mut thesis = g.node(0).unwrap();
    // The HMC6343 of a fresh board answers at once (powered before t = 0).
    let p = detect(&mut thesis.sensor_bus, &mut thesis.delay);
    assert_eq!(
        p.chip_set(),
        Some(Found::Thesis {
            accel_address: 0x53
        })
    );
    assert_eq!(p.lsm6dsox, [Presence::Absent; 2]);
    let mut current = g.node(1).unwrap();
    let p = detect(&mut current.sensor_bus, &mut current.delay);
    assert_eq!(
        p.chip_set(),
        Some(Found::Lsm6dsoxMmc5983ma { imu_address: 0x6A })
    );
    assert_eq!(
        (p.adxl345, p.hmc6343),
        ([Presence::Absent; 2], Presence::Absent)
    );
}

#[test]
fn drivers_read_the_boards_true_gravity_rate_and_field() {
    let g = garment(true);
    let h = g.node(1).unwrap();
    let mut imu = Lsm6dsox::new(h.sensor_bus, 0x6A, lsm6dsox::Config::default());
    imu.init().unwrap();
    let mut mag = Mmc5983ma::new(h.sensor_bus, mmc5983ma::Config::default());
    mag.init().unwrap();
    h.clock.set_ns(100 * MS);
    assert!(imu.data_ready().unwrap().accel);
    let s = imu.read_raw().unwrap();
    assert!(
        !imu.data_ready().unwrap().accel,
        "reading the outputs clears XLDA"
    );
    assert!(mag.data_ready().unwrap());
    let f = mag.read_raw().unwrap();

    let truth = g.truth(1, 100 * MS).unwrap();
    let up = truth.rotation.tmul_vec(Vec3::Z);
    let field = truth.rotation.tmul_vec(g.scene().env.earth());
    let c = lsm6dsox::Config::default();
    let g_per = c.accel_range.ug_per_lsb() as f64 * 1e-6;
    let accel = Vec3::new(s.accel.x as f64, s.accel.y as f64, s.accel.z as f64) * g_per;
    assert!((accel - up).norm() < 2e-3, "{accel:?} vs {up:?}");
    let dps = c.gyro_range.udps_per_lsb() as f64 * 1e-6;
    let rate = Vec3::new(s.gyro.x as f64, s.gyro.y as f64, s.gyro.z as f64) * dps;
    assert!(rate.norm() < 0.1, "still, yet {rate:?} °/s");
    let (x, y, z) = f.centred();
    let ut = 100.0 / mmc5983ma::registers::COUNTS_PER_GAUSS_18BIT as f64;
    let measured = Vec3::new(x as f64, y as f64, z as f64) * ut;
    assert!(
        (measured - field).norm() < 0.05,
        "{measured:?} vs {field:?}"
    );
}

#[test]
fn a_lost_imu_is_a_bus_error_and_init_recovers_it() {
    let mut cfg = GarmentConfig::<2>::new(3);
    cfg.boards[1].chips = ChipSet::Lsm6dsoxMmc5983ma;
    cfg.boards[1].faults.imu.nack_after = Some(6); // init (5) and one read
    let g = Garment::new(StillPose::default(), cfg);
    let h = g.node(1).unwrap();
    let mut imu = Lsm6dsox::new(h.sensor_bus, 0x6A, lsm6dsox::Config::default());
    imu.init().unwrap();
    h.clock.set_ns(20 * MS);
    imu.read_raw().unwrap();
    assert!(matches!(imu.read_raw(), Err(lsm6dsox::Error::Bus(_))));
    g.board(1).unwrap().imu.borrow_mut().faults.knobs.nack_after = None;
    imu.init().unwrap();
}
