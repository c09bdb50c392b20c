//! The suit configuration: the documented example parses, refusals name file, key and reason.

use std::path::Path;

use tier2_pipeline::config::{ConfigError, FilterChoice, SuitConfig};

fn parse(text: &str) -> Result<SuitConfig, ConfigError> {
    SuitConfig::parse(text, Path::new("test-suit.toml"))
}

#[test]
fn the_example_suit_toml_is_the_default_garment() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../suit.toml");
    let config = SuitConfig::load(&path).expect("suit.toml parses");
    let default = SuitConfig::default();
    assert_eq!(config.sensors, default.sensors);
    assert_eq!(config.body, default.body);
    assert_eq!(config.filter, default.filter);
    assert_eq!(config.recording, default.recording);
    assert_eq!(config.sample_rate_hz, 60.0);
}

#[test]
fn unknown_keys_are_refused_with_their_path() {
    let e = parse("[garment]\nsample_rate = 60\n").unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("test-suit.toml: "), "{msg}");
    assert!(msg.contains("sample_rate"), "{msg}");

    // Keys of our own tables are refused by the parser, with line and column.
    let msg = parse("[body]\nneck = 0.1\n").unwrap_err().to_string();
    assert!(
        msg.contains("unknown field `neck`") && msg.contains("line 2"),
        "{msg}"
    );

    let e = parse("[[calibration.sensor]]\nid = 1\nfudge = 2\n").unwrap_err();
    assert!(
        matches!(&e, ConfigError::UnknownKey { key, .. } if key.ends_with("fudge")),
        "{e}"
    );
}

#[test]
fn an_unknown_filter_is_refused_at_its_line_with_the_names_it_could_be() {
    let e = parse("[filter]\nname = \"magic\"\n").unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, ConfigError::Parse { .. }), "{text}");
    assert!(text.contains("line 2, column 8"), "{text}");
    assert!(
        text.contains("`magic`") && text.contains("`thesis` or `quaternion`"),
        "{text}"
    );
}

#[test]
fn bad_values_name_the_key_and_the_reason() {
    let cases = [
        ("[[sensor]]\nid = 16\nsegment = \"torso\"\n", "sensor[0].id", "not 0..=15"),
        (
            "[[sensor]]\nid = 1\nsegment = \"left_arm\"\n",
            "sensor[0].segment",
            "unknown segment",
        ),
        (
            "[[sensor]]\nid = 1\nsegment = \"torso\"\n[[sensor]]\nid = 1\nsegment = \"left_shin\"\n",
            "sensor[1].id",
            "listed twice",
        ),
        (
            "[[sensor]]\nid = 1\nsegment = \"torso\"\n[[sensor]]\nid = 2\nsegment = \"torso\"\n",
            "sensor[1].segment",
            "already carries sensor 1",
        ),
        ("[body]\nthigh = -0.4\n", "body.thigh", "not a length"),
        ("[garment]\nsample_rate_hz = 0.0\n", "garment.sample_rate_hz", "not a rate"),
        (
            "[filter]\nname = \"thesis\"\nmapping = \"xyz\"\n",
            "filter.mapping",
            "unknown mapping",
        ),
        (
            "[filter]\nname = \"thesis\"\nkalman_r = 0.0\n",
            "filter.kalman_q",
            "R > 0",
        ),
        ("[filter]\nmapping = \"thesis\"\n", "filter.mapping", "thesis filter only"),
        (
            "[filter]\nname = \"thesis\"\n[filter.quaternion]\ntau_acc = 3.0\n",
            "filter.quaternion",
            "quaternion filter only",
        ),
        (
            "[filter.quaternion]\ntau_compass = -1.0\n",
            "filter.quaternion",
            "finite and positive",
        ),
        (
            "[filter.quaternion]\ncompass_dip_deg = 90.0\n",
            "filter.quaternion",
            "compass_dip_deg",
        ),
    ];
    for (text, key, reason) in cases {
        let e = parse(text).unwrap_err();
        match &e {
            ConfigError::BadValue {
                file,
                key: k,
                reason: r,
            } => {
                assert_eq!(file, Path::new("test-suit.toml"));
                assert_eq!(k, key, "{text}");
                assert!(r.contains(reason), "{text}: {r}");
            }
            other => panic!("{text}: expected a bad value, got {other}"),
        }
    }
}

#[test]
fn wrong_types_are_refused_with_the_position() {
    let e = parse("[garment]\nsample_rate_hz = \"fast\"\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, ConfigError::Parse { .. }), "{msg}");
    assert!(
        msg.contains("line 2") || msg.contains("sample_rate_hz"),
        "{msg}"
    );
}

#[test]
fn settings_are_taken() {
    let c = parse(
        "[garment]\nsample_rate_hz = 30\n\
         [[sensor]]\nid = 4\nsegment = \"right_forearm\"\nmounting = { yaw_deg = 180.0 }\n\
         [filter]\nname = \"thesis\"\nmapping = \"exact_zyx\"\nkalman = false\n\
         [[calibration.sensor]]\nid = 4\naccel = { sensitivity_mg = [3.8, 3.9, 4.0], offset_mg = [1.0, 2.0, 3.0] }\n",
    )
    .unwrap();
    assert_eq!(c.sample_rate_hz, 30.0);
    assert_eq!(c.sensors.len(), 1);
    let s = c.sensors[0];
    assert_eq!(s.id.get(), 4);
    // yaw 180°: board x points back along the segment's −x.
    let x = s.board_to_segment * nalgebra::Vector3::x();
    assert!((x.x + 1.0).abs() < 1e-6);
    let FilterChoice::Thesis(t) = c.filter else {
        panic!("expected the thesis filter, got {:?}", c.filter)
    };
    assert_eq!(t.mapping, fusion::GyroMapping::ExactZyx);
    assert!(t.kalman.is_none());
    let cal = c.calibration.get(s.id).unwrap();
    assert_eq!(cal.accel.sensitivity_mg, [3.8, 3.9, 4.0]);
}

#[test]
fn quaternion_parameters_are_taken_and_unknown_ones_refused() {
    let c = parse("[filter.quaternion]\ntau_compass = 2.5\ncompass_dip_deg = 58.0\n").unwrap();
    let FilterChoice::Quaternion(q) = c.filter else {
        panic!("expected the quaternion filter, got {:?}", c.filter)
    };
    assert_eq!(q.tau_compass, 2.5);
    assert_eq!(q.compass_dip_deg, 58.0);
    // The rest keep their defaults.
    assert_eq!(q.tau_acc, fusion::QuaternionConfig::DEFAULT.tau_acc);

    let msg = parse("[filter.quaternion]\ntau_compas = 2.5\n")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("tau_compas") && msg.contains("line 2"),
        "{msg}"
    );
}

/// Calibrations are validated where they are loaded (issue 15, item 5): each of these was
/// accepted silently before, and a NaN one froze the torso at identity.
#[test]
fn unusable_calibrations_are_refused_naming_file_and_entry() {
    let dir = std::env::temp_dir().join(format!("tier2-calib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let accel = |s: &str| {
        format!("[[sensor]]\nid = 3\n[sensor.accel]\nsensitivity_mg = {s}\noffset_mg = [0.0, 0.0, 0.0]\n")
    };
    let suit = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../suit.toml"))
        .unwrap();
    for (name, text, needle) in [
        ("nan", accel("[nan, 3.9, 3.9]"), "accel"),
        ("zero", accel("[0.0, 3.9, 3.9]"), "accel"),
        ("inf", accel("[inf, 3.9, 3.9]"), "accel"),
        ("id99", "[[sensor]]\nid = 99\n".to_string(), "above 15"),
        ("id200", "[[sensor]]\nid = 200\n".to_string(), "above 15"),
        (
            "dup",
            "[[sensor]]\nid = 2\n[[sensor]]\nid = 2\n".to_string(),
            "sensor[1]",
        ),
        (
            "typo",
            "[[sensor]]\nid = 2\n[sensor.accell]\n".to_string(),
            "accell",
        ),
        ("suit", suit, "unknown key"),
    ] {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, &text).unwrap();
        let e = parse(&format!(
            "[calibration]\nfile = {:?}\n",
            file.display().to_string()
        ))
        .expect_err(name);
        let msg = e.to_string();
        assert!(msg.contains(&format!("{name}.toml")), "{name}: {msg}");
        assert!(msg.contains(needle), "{name}: {msg}");
    }
    // Inline entries are checked too.
    let e = parse("[[calibration.sensor]]\nid = 1\n[calibration.sensor.gyro]\nzero_4x = [0.0, 0.0, 0.0, 0.0]\nzero_1x = [0.0, 0.0, 0.0, 0.0]\nsens_4x = [0.0, 1.0, 1.0, 1.0]\nsens_1x = [1.0, 1.0, 1.0, 1.0]\n")
        .unwrap_err();
    assert!(e.to_string().contains("calibration.sensor[0]"), "{e}");
}

#[test]
fn the_body_heading_mode_is_read_and_an_unknown_one_refused() {
    use fusion::body::heading::HeadingMode;
    assert_eq!(parse("").unwrap().heading, HeadingMode::Compass);
    for (name, mode) in [
        ("compass", HeadingMode::Compass),
        ("joints", HeadingMode::Joints),
        ("no-compass", HeadingMode::NoCompass),
    ] {
        let c = parse(&format!("[body]\nheading = \"{name}\"\n")).unwrap();
        assert_eq!(c.heading, mode, "{name}");
    }
    let e = parse("[body]\nheading = \"gps\"\n").unwrap_err();
    let text = e.to_string();
    assert!(text.contains("line 2"), "{text}");
    assert!(
        text.contains("`gps`") && text.contains("`joints`") && text.contains("`no-compass`"),
        "{text}"
    );
}
