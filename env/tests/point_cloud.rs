//! Point clouds lifted from rendered depth land on the scene's known geometry: Table A's top
//! (z = 0.75 m, x from 2.6 to 3.4 m, y from -0.6 to 0.6 m) and the floor (z = 0).

mod common;

use m4d_env::point_cloud::{Workspace, camera_points, fused_point_cloud};
use m4d_env::{Env, EnvConfig, GlBackend};

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

#[test]
fn lifted_points_land_on_the_table_top_and_the_floor() {
    let config = EnvConfig {
        cameras: vec!["front".into(), "rear".into()],
        depth: true,
        image_width: 160,
        image_height: 120,
        ..common::small_config(GlBackend::Egl)
    };
    let mut env = Env::new(config).unwrap();
    env.reset(0).unwrap();
    // the robot 1 m before Table A's near edge (x = 2.6), facing it: the rear camera (on the
    // mast, 1.48 m up, looking forward over the robot) sees the top, the front one the floor
    env.physics_mut().set_base_pose([1.6, 0.0, 0.0]);
    env.physics_mut().forward();
    let images = env.render().unwrap();
    let image = |name: &str| images.iter().find(|i| i.camera == name).unwrap();

    let near_table = Workspace { min: [2.3, -1.0, 0.70], max: [3.7, 1.0, 0.80] };
    let top = camera_points(env.physics(), image("rear"), &near_table).unwrap();
    assert!(top.len() > 500, "{} table-top points", top.len());
    let z = median(top.iter().map(|p| p.xyz[2]).collect());
    let near_edge = top.iter().map(|p| p.xyz[0]).fold(f64::INFINITY, f64::min);
    let (y_min, y_max) =
        top.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.xyz[1]), hi.max(p.xyz[1])));
    println!("rear: {} points, top at z {z:.4}, near edge at x {near_edge:.4}, y {y_min:.3} to {y_max:.3}", top.len());
    assert!((z - 0.75).abs() < 0.003, "table top at {z}");
    assert!((near_edge - 2.6).abs() < 0.01, "near edge at {near_edge}");
    assert!(y_min > -0.61 && y_max < 0.61 && y_max - y_min > 0.5, "y from {y_min} to {y_max}");
    // the top's colour: the same wood nearly everywhere
    let mean_red = top.iter().map(|p| p.rgb[0]).sum::<f64>() / top.len() as f64;
    assert!(top.iter().filter(|p| (p.rgb[0] - mean_red).abs() < 0.2).count() > top.len() * 9 / 10);

    let before_table = Workspace { min: [1.9, -0.5, -0.05], max: [2.5, 0.5, 0.05] };
    let floor = camera_points(env.physics(), image("front"), &before_table).unwrap();
    assert!(floor.len() > 500, "{} floor points", floor.len());
    let z = median(floor.iter().map(|p| p.xyz[2]).collect());
    let spread = floor.iter().map(|p| p.xyz[2].abs()).fold(0.0, f64::max);
    println!("front: {} floor points, median z {z:.5}, largest |z| {spread:.5}", floor.len());
    assert!(z.abs() < 0.002 && spread < 0.01, "floor at {z}, up to {spread}");

    // both cameras fused and sampled down
    let workspace = Workspace { min: [1.0, -1.5, -0.05], max: [3.7, 1.5, 1.0] };
    let cloud = fused_point_cloud(env.physics(), &images, &workspace, 256).unwrap();
    assert_eq!(cloud.len(), 256);
    assert!(cloud.iter().all(|p| workspace.contains(&p.xyz)));
    // images without depth are refused with the reason
    let mut plain = images.clone();
    plain[0].depth = None;
    let error = fused_point_cloud(env.physics(), &plain, &workspace, 16).unwrap_err().to_string();
    assert!(error.contains("without depth"), "{error}");
}
