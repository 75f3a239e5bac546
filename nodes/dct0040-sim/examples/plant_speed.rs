//! How many plant steps per second this machine integrates (the ceiling of `--speed`).
//! `cargo run --release -p dct0040-sim --example plant_speed`

use dct0040_sim::{ChestModel, Plant, PlantConfig, PLANT_RATE_HZ};
use nalgebra::Vector3;
use std::time::Instant;

fn main() {
    let mut plant = Plant::new(PlantConfig {
        chest: Some(ChestModel::tsitlik(-0.127)),
        ..PlantConfig::default()
    })
    .expect("prototype plant");
    plant.set_torque(Vector3::repeat(-0.01));
    let steps = 100_000;
    let t = Instant::now();
    for _ in 0..steps {
        plant.step();
    }
    let s = t.elapsed().as_secs_f64();
    let rate = steps as f64 / s;
    println!(
        "{rate:.0} steps/s = {:.1}x real time at {PLANT_RATE_HZ} Hz ({:.2} us/step); z = {:?}",
        rate / PLANT_RATE_HZ,
        s / steps as f64 * 1e6,
        plant.platform_position().map(|p| p.z)
    );
}
