//! The garment as a whole: determinism, seeds, the scheduler contract, handles.

use embedded_hal::i2c::I2c;
use sim_bus::motions::{FullBodySequence, StillPose};
use sim_bus::{Garment, GarmentConfig, SimNode};

#[test]
fn different_seeds_draw_different_units_and_noise() {
    let read_accel = |seed: u64| {
        let g = Garment::new(StillPose::default(), GarmentConfig::<9>::new(seed));
        let h = g.node(3).unwrap();
        let mut bus = h.sensor_bus;
        bus.write(0x53, &[0x2D, 0x08]).unwrap();
        let mut samples = Vec::new();
        for _ in 0..20 {
            h.clock.advance_ns(10_000_000);
            let mut b = [0u8; 6];
            bus.write_read(0x53, &[0x32], &mut b).unwrap();
            samples.push(b);
        }
        let errors = g.board(3).unwrap().adxl.borrow().errors;
        (samples, errors)
    };
    let (s1, e1) = read_accel(1);
    let (s1b, e1b) = read_accel(1);
    let (s2, e2) = read_accel(2);
    assert_eq!((&s1, e1), (&s1b, e1b));
    assert_ne!(e1, e2);
    assert_ne!(s1, s2);
    // Within one unit the noise varies sample to sample.
    assert!(s1.windows(2).any(|w| w[0] != w[1]));
}

#[test]
fn scheduler_ticks_each_board_at_its_own_period_with_the_clock_set() {
    let mut cfg = GarmentConfig::<3>::new(4);
    cfg.boards[0].phase_ns = Some(1_000);
    cfg.boards[0].clock_ppm = Some(0.0);
    cfg.boards[1].phase_ns = Some(5_000_000);
    cfg.boards[1].clock_ppm = Some(100.0);
    cfg.boards[2].phase_ns = Some(2_000);
    let g = Garment::new(StillPose::default(), cfg);
    let clocks: [_; 3] = core::array::from_fn(|i| g.node(i).unwrap().clock);
    let mut log: Vec<(usize, u64)> = Vec::new();
    let log_cell = std::cell::RefCell::new(&mut log);
    let mut n0 = || log_cell.borrow_mut().push((0, clocks[0].now_ns()));
    let mut n1 = || log_cell.borrow_mut().push((1, clocks[1].now_ns()));
    // Board 2's node overruns: every tick takes 40 ms of delays (2.4 periods).
    let mut n2 = || {
        log_cell.borrow_mut().push((2, clocks[2].now_ns()));
        clocks[2].advance_ns(40_000_000);
    };
    let stats = {
        let mut nodes: [&mut dyn SimNode; 3] = [&mut n0, &mut n1, &mut n2];
        g.run_until(
            1_000_000_000,
            &mut nodes,
            &mut sim_bus::link::CountingSink::default(),
        )
    };
    let t0: Vec<u64> = log.iter().filter(|e| e.0 == 0).map(|e| e.1).collect();
    let t1: Vec<u64> = log.iter().filter(|e| e.0 == 1).map(|e| e.1).collect();
    let t2: Vec<u64> = log.iter().filter(|e| e.0 == 2).map(|e| e.1).collect();
    assert_eq!(t0.len(), 60);
    assert!(t0.windows(2).all(|w| w[1] - w[0] == 16_666_667));
    assert_eq!(t0[0], 1_000);
    // +100 ppm: a period 100 ppm longer.
    assert!(t1.windows(2).all(|w| w[1] - w[0] == 16_668_333));
    assert_eq!(t1[0], 5_000_000);
    // Ticks of the on-time boards run in time order.
    let on_time: Vec<u64> = log.iter().filter(|e| e.0 != 2).map(|e| e.1).collect();
    assert!(on_time.windows(2).all(|w| w[0] <= w[1]));
    // The overrunning board: each tick starts when the previous one ended, and missed tick
    // times are skipped rather than queued.
    assert!(t2.windows(2).all(|w| w[1] - w[0] == 40_000_000), "{t2:?}");
    // 26 ticks: the last is due at 983.3 ms and starts late, at 1000.002 ms.
    assert_eq!(t2.len(), 26);
    let b2 = g.board(2).unwrap();
    assert_eq!(stats.overruns, b2.overruns());
    assert!(b2.overruns() == 25 && b2.skipped() > 0 && stats.skipped == b2.skipped());
    assert_eq!(stats.ticks, 60 + t1.len() as u64 + 26);
}

#[test]
fn handles_out_of_range_are_none_and_truth_is_exposed() {
    let g = Garment::new(StillPose::default(), GarmentConfig::<9>::new(1));
    assert!(g.node(9).is_none() && g.board(9).is_none() && g.truth(9, 0).is_none());
    let t = g.truth(0, 0).unwrap();
    // Torso board upright: its x axis points up.
    assert!((t.rotation.col(0).z - 1.0).abs() < 1e-12);
}

#[test]
fn a_nine_board_garment_fits_a_small_mcu_ram() {
    // The QEMU board (4 MiB, no heap) holds the whole garment statically.
    let size = core::mem::size_of::<Garment<FullBodySequence, 9>>();
    println!("Garment<FullBodySequence, 9>: {size} bytes");
    assert!(size < 256 * 1024, "{size} bytes");
}
