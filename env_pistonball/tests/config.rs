//! Every invalid config value is rejected with an error naming the field and range.

use env_pistonball::batch::BatchEnv;
use env_pistonball::config::{Config, ConfigError, ObsDtype, ObsMode};

fn field_of(err: &ConfigError) -> &'static str {
    match err {
        ConfigError::OutOfRange { field, .. } | ConfigError::Parse { field, .. } => field,
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[track_caller]
fn rejected(key: &str, value: &str) -> String {
    let mut config = Config::paper();
    let before = config.clone();
    let err = config.set(key, value).expect_err("value must be rejected");
    assert_eq!(field_of(&err), key);
    assert_eq!(
        config, before,
        "a rejected --set leaves the config unchanged"
    );
    let text = err.to_string();
    assert!(text.contains(key), "error names the field: {text}");
    text
}

#[test]
fn every_invalid_value_is_rejected() {
    assert!(rejected("n_pistons", "1").contains("2..=64"));
    assert!(rejected("n_pistons", "0").contains("2..=64"));
    assert!(rejected("n_pistons", "65").contains("2..=64"));
    assert!(rejected("n_pistons", "-3").contains("integer"));
    assert!(rejected("max_cycles", "0").contains(">= 1"));
    assert!(rejected("ball_friction", "-0.1").contains(">= 0"));
    assert!(rejected("ball_elasticity", "-1").contains(">= 0"));
    assert!(rejected("ball_mass", "0").contains("> 0"));
    assert!(rejected("local_ratio", "-0.01").contains("[0, 1]"));
    assert!(rejected("local_ratio", "1.5").contains("[0, 1]"));
    for key in [
        "time_penalty",
        "ball_mass",
        "ball_friction",
        "ball_elasticity",
        "local_ratio",
    ] {
        rejected(key, "NaN");
        rejected(key, "inf");
        rejected(key, "abc");
    }
    assert!(rejected("continuous", "yes").contains("true or false"));
    assert!(rejected("obs_mode", "rgb").contains("vector, local, pixels or pixels64"));
}

#[test]
fn validate_catches_direct_edits() {
    let c = Config {
        time_penalty: f32::NAN,
        ..Config::default()
    };
    assert_eq!(field_of(&c.validate().unwrap_err()), "time_penalty");
    let c = Config {
        n_pistons: 1,
        ..Config::default()
    };
    assert_eq!(field_of(&c.validate().unwrap_err()), "n_pistons");
    // The batch refuses an invalid config too.
    assert!(BatchEnv::new(&c, &[0]).is_err());
    assert!(
        BatchEnv::new(&Config::default(), &[]).is_err(),
        "a batch needs seeds"
    );
}

#[test]
fn unknown_fields_and_bad_toml() {
    let mut c = Config::default();
    let err = c.set("n_piston", "3").unwrap_err();
    assert!(matches!(err, ConfigError::UnknownField(_)));
    assert!(
        err.to_string().contains("n_pistons"),
        "lists the known fields: {err}"
    );
    assert!(matches!(
        Config::from_toml_str("n_piston = 3"),
        Err(ConfigError::Toml(_))
    ));
    assert!(matches!(
        Config::from_toml_str("n_pistons = \"x\""),
        Err(ConfigError::Toml(_))
    ));
    let err = Config::from_toml_str("max_cycles = 0").unwrap_err();
    assert_eq!(field_of(&err), "max_cycles");
}

#[test]
fn set_accepts_every_field() {
    let mut c = Config::default();
    for (k, v) in [
        ("n_pistons", "15"),
        ("time_penalty", "-0.2"),
        ("continuous", "false"),
        ("random_drop", "false"),
        ("random_rotate", "false"),
        ("ball_mass", "2"),
        ("ball_friction", "0.5"),
        ("ball_elasticity", "0"),
        ("max_cycles", "50"),
        ("local_ratio", "0.25"),
        ("obs_mode", "pixels64"),
    ] {
        c.set(k, v).unwrap();
    }
    assert_eq!(c.n_pistons, 15);
    assert_eq!(c.time_penalty, -0.2);
    assert!(!c.continuous && !c.random_drop && !c.random_rotate);
    assert_eq!(
        (c.ball_mass, c.ball_friction, c.ball_elasticity),
        (2.0, 0.5, 0.0)
    );
    assert_eq!(
        (c.max_cycles, c.local_ratio, c.obs_mode),
        (50, 0.25, ObsMode::Pixels64)
    );
}

#[test]
fn defaults_and_layouts() {
    let d = Config::default();
    assert_eq!(
        (d.n_pistons, d.continuous, d.random_drop, d.random_rotate),
        (20, true, true, true)
    );
    assert_eq!(
        (d.time_penalty, d.max_cycles, d.local_ratio),
        (-0.1, 125, 0.0)
    );
    let p = Config::paper();
    assert_eq!(
        (p.n_pistons, p.continuous, p.random_drop, p.random_rotate),
        (15, false, false, true)
    );
    let mut c = Config::paper();
    let v = c.obs_layout();
    assert_eq!(
        (v.dtype, v.bytes_per_agent),
        (ObsDtype::F32, v.shape[0] * 4)
    );
    c.obs_mode = ObsMode::Pixels;
    assert_eq!(c.obs_layout().shape, vec![457, 120, 3]);
    assert_eq!(c.obs_layout().bytes_per_agent, 164_520);
    c.obs_mode = ObsMode::Pixels64;
    assert_eq!(c.obs_layout().shape, vec![4, 64, 64]);
    assert_eq!(c.obs_layout().bytes_per_agent, 16_384);
    assert_ne!(c.fingerprint(), Config::paper().fingerprint());
}
