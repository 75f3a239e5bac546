//! The plant on its own (no I/O): energy, self-locking, model consistency, chest.

use cpr_model::control::{computed_torque, PdGains, ScrewSetpoint, ScrewState};
use cpr_model::dynamics::{dynamics_at_screw_state, inverse_dynamics};
use cpr_model::eq33::paper_trajectory;
use cpr_model::jacobian::screw_motion;
use cpr_model::kinematics::screw_angles_at;
use cpr_model::{inverse_kinematics, RobotModel, RobotParams};
use dct0040_sim::plant::{Energy, PLANT_DT};
use dct0040_sim::{ChestModel, LockingMode, Mismatch, Plant, PlantConfig};
use nalgebra::Vector3;

fn model() -> RobotModel {
    RobotModel::prototype()
}

fn plant(config: PlantConfig) -> Plant {
    Plant::new(config).unwrap()
}

/// Screw angles/rates for a platform position and velocity of the nominal model.
fn screw_state_at(p: Vector3<f64>, v: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let m = model();
    let c = inverse_kinematics(&m, &p).unwrap();
    let s = screw_motion(&m, &c, &v, &Vector3::zeros()).unwrap();
    (s.angle, s.rate)
}

fn run(plant: &mut Plant, seconds: f64) {
    let t = plant.time() + seconds;
    plant.advance_to(t);
}

/// Energy drift of a free bounce on an undamped chest (no torque, no friction, no lock).
fn bounce_energy_drift(mismatch: Mismatch, seconds: f64) -> (f64, f64, f64, f64) {
    let home = model().home_position();
    let chest = ChestModel::tsitlik(home.z + 0.002).undamped();
    let mut p = plant(PlantConfig {
        locking: LockingMode::Off,
        chest: Some(chest),
        end_stops: false,
        mismatch,
        ..PlantConfig::default()
    });
    // Start 2 mm into the chest moving up at 0.3 m/s.
    let (th, w) = screw_state_at(home, Vector3::new(0.0, 0.0, 0.3));
    p.set_state(th, w).unwrap();
    let e0 = p.energy();
    let mut worst: f64 = 0.0;
    let mut min_z = f64::INFINITY;
    let mut max_z = f64::NEG_INFINITY;
    let steps = (seconds / 0.01).round() as usize;
    for n in 0..steps {
        run(&mut p, 0.01);
        assert!(
            p.fault().is_none(),
            "{:?} at {n}: {:?}",
            p.fault(),
            p.platform_position()
        );
        let e = p.energy();
        worst = worst.max((e.total() - e0.total()).abs());
        let z = p.platform_position().unwrap().z;
        min_z = min_z.min(z);
        max_z = max_z.max(z);
    }
    assert!((p.time() - seconds).abs() < 1e-6);
    // It really bounced: up by several mm, down into the chest.
    assert!(
        max_z > home.z + 0.003 && min_z < home.z - 0.001,
        "{min_z} {max_z}"
    );
    (worst, e0.kinetic, min_z, max_z)
}

/// No torque, no friction, no lock; an undamped chest is the only support. The total
/// energy T + V + chest elastic stays constant: drift over 10 s < 1e-6 J against a motion
/// energy of 0.018 J (measured: 3.9e-8 J; the error comes from the contact's stiffness
/// step at D = 0, which a fixed step straddles). The nut masses are set to zero here: with massive nuts sliding
/// freely on their inclined rails the platform resting on the chest is laterally unstable
/// (a physical instability, growth ~6 /s, which round-off excites); see the 1 s test below
/// for the full masses.
#[test]
fn energy_is_conserved_over_10_s_without_torque_friction_or_lock() {
    let m = Mismatch::parse("nut_mass=1e-4,leg_mass=1e-4").unwrap();
    let (worst, scale, lo, hi) = bounce_energy_drift(m, 10.0);
    println!("energy drift over 10 s: {worst:.3e} J (motion energy {scale:.3e} J, z in [{lo:.4}, {hi:.4}] m)");
    assert!(worst < 1e-6, "energy drift {worst:e} J");
}

/// The same with the prototype's masses, over the 1.5 s before the lateral instability
/// (excited by round-off only) grows beyond a micrometre.
#[test]
fn energy_is_conserved_with_full_masses() {
    let (worst, scale, lo, hi) = bounce_energy_drift(Mismatch::default(), 1.5);
    println!("energy drift over 1.5 s: {worst:.3e} J (motion energy {scale:.3e} J, z in [{lo:.4}, {hi:.4}] m)");
    assert!(worst < 1e-6, "energy drift {worst:e} J");
}

#[test]
fn zero_torque_from_a_moving_state_comes_to_rest_and_stays() {
    for locking in [LockingMode::default(), LockingMode::Power] {
        let home = model().home_position();
        let mut p = plant(PlantConfig {
            locking,
            ..PlantConfig::default()
        });
        let (th, w) = screw_state_at(home, Vector3::new(0.01, 0.0, -0.2));
        p.set_state(th, w).unwrap();
        p.step();
        let held = p.screw_angles();
        assert_eq!(p.screw_rates(), Vector3::zeros(), "{locking:?}");
        assert_eq!(p.locked(), [true; 3]);
        run(&mut p, 2.0);
        assert_eq!(
            p.screw_angles(),
            held,
            "gravity back-drove the screws ({locking:?})"
        );
        assert!(p.works().lock_loss > 0.0);
    }
}

#[test]
fn zero_torque_while_pressed_into_the_chest_holds() {
    for locking in [LockingMode::default(), LockingMode::Power] {
        let home = model().home_position();
        // 30 mm deep: ~ 262 N pushing the platform up.
        let chest = ChestModel::tsitlik(home.z + 0.030);
        let mut p = plant(PlantConfig {
            locking,
            chest: Some(chest),
            ..PlantConfig::default()
        });
        let (th, w) = screw_state_at(home, Vector3::new(0.0, 0.0, 0.1));
        p.set_state(th, w).unwrap();
        run(&mut p, 1.0);
        let z = p.platform_position().unwrap().z;
        assert!((z - home.z).abs() < 1e-3, "z = {z}");
        let held = p.screw_angles();
        let f = p.chest_force();
        assert!(f > 200.0, "chest force {f} N");
        run(&mut p, 1.0);
        assert_eq!(p.screw_angles(), held, "the chest back-drove the screws");
        // Without the lock the chest would push it up at once.
        let mut free = plant(PlantConfig {
            locking: LockingMode::Off,
            chest: Some(chest),
            ..PlantConfig::default()
        });
        free.set_state(held, Vector3::zeros()).unwrap();
        run(&mut free, 0.01);
        assert!(free.platform_position().unwrap().z > z + 1e-3);
    }
}

#[test]
fn a_small_nonzero_torque_is_not_locked_in_hold_mode() {
    // The default plant is the model: a holding torque slightly below G lets the platform
    // sink, exactly as the model says (and as the controller expects).
    let m = model();
    let home = m.home_position();
    let mut p = plant(PlantConfig::default());
    let (th, _) = screw_state_at(home, Vector3::zeros());
    p.set_state(th, Vector3::zeros()).unwrap();
    let g = dynamics_at_screw_state(&m, &th, &Vector3::zeros())
        .unwrap()
        .gravity;
    p.set_torque(g * 0.9);
    let expect = dynamics_at_screw_state(&m, &th, &Vector3::zeros())
        .unwrap()
        .acceleration(&Vector3::zeros(), &(g * 0.9))
        .unwrap();
    p.step();
    assert_eq!(p.locked(), [false; 3]);
    assert!((p.acceleration().unwrap() - expect).norm() < 1e-3 * expect.norm());
    // Power mode: the load would drive the motor, so it stays locked.
    let mut q = plant(PlantConfig {
        locking: LockingMode::Power,
        ..PlantConfig::default()
    });
    q.set_state(th, Vector3::zeros()).unwrap();
    q.set_torque(g * 0.9);
    run(&mut q, 0.1);
    assert_eq!(q.screw_angles(), th);
    // ... and moves as soon as the motor drives it up.
    q.set_torque(g * 1.5);
    run(&mut q, 0.01);
    assert!(q.screw_angles().iter().zip(th.iter()).all(|(a, b)| a > b));
}

fn sample_state() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (th, w) = screw_state_at(
        Vector3::new(0.012, -0.008, -0.115),
        Vector3::new(0.05, 0.02, -0.1),
    );
    (th, w, Vector3::new(300.0, -150.0, 800.0))
}

#[test]
fn inverse_dynamics_torque_produces_the_model_acceleration() {
    let m = model();
    let (th, w, acc) = sample_state();
    let tau = inverse_dynamics(&m, &th, &w, &acc).unwrap();
    for locking in [LockingMode::default(), LockingMode::Off] {
        let mut p = plant(PlantConfig {
            locking,
            ..PlantConfig::default()
        });
        p.set_state(th, w).unwrap();
        p.set_torque(tau);
        let a = p.free_acceleration().unwrap();
        assert!((a - acc).norm() < 1e-9 * acc.norm(), "{a} vs {acc}");
        p.step();
        assert_eq!(p.locked(), [false; 3]);
        // After one step the rates moved by ~acc·dt.
        let dw = p.screw_rates() - w;
        assert!((dw - acc * PLANT_DT).norm() < 1e-3 * (acc * PLANT_DT).norm());
    }
}

#[test]
fn mismatch_changes_the_acceleration_by_the_expected_amount() {
    let m = model();
    let (th, w, acc) = sample_state();
    let tau = inverse_dynamics(&m, &th, &w, &acc).unwrap();
    let mismatch = Mismatch::parse(
        "platform_mass=1.2,nut_mass=0.8,payload_kg=0.3,viscous_friction=2e-6,coulomb_friction=1e-4",
    )
    .unwrap();
    let mut true_params = RobotParams::prototype();
    true_params.dynamics.platform_mass = 0.4 * 1.2 + 0.3;
    true_params.dynamics.nut_mass = 0.4 * 0.8;
    let truth = RobotModel::new(true_params).unwrap();
    let friction = w.map(|x| 2e-6 * x + 1e-4 * x.tanh());
    let expect = dynamics_at_screw_state(&truth, &th, &w)
        .unwrap()
        .acceleration(&w, &(tau - friction))
        .unwrap();
    let mut p = plant(PlantConfig {
        mismatch,
        ..PlantConfig::default()
    });
    p.set_state(th, w).unwrap();
    p.set_torque(tau);
    let a = p.free_acceleration().unwrap();
    assert!((a - expect).norm() < 1e-9 * expect.norm());
    // The difference is real (tens of percent with these numbers).
    assert!((a - acc).norm() > 0.05 * acc.norm(), "{a} vs {acc}");
    assert!(Mismatch::parse("platform_mass=-1").is_err());
    assert!(Mismatch::parse("mass=1").is_err());
    assert!(Mismatch::parse("nut_mass=x").is_err());
}

/// A 1 kHz computed-torque controller with the paper's gains on the default plant
/// (self-locking on): the joint errors follow eq 32, ë + 50 ė + 625 e = 0, i.e.
/// e(t) = e0 (1 + 25 t) e^{−25 t} from rest error e0, along the whole eq 33 trajectory
/// (which lowers the platform under gravity for half of the time).
/// Runs a 1 kHz computed-torque controller with the paper's gains along eq 33 from an
/// initial joint error e0; returns the worst |e − e_eq32| / |e0| and the final error.
fn track_eq33(locking: LockingMode) -> (f64, f64) {
    let m = model();
    let gains = PdGains::paper();
    let mut p = plant(PlantConfig {
        locking,
        ..PlantConfig::default()
    });
    let sp = |t: f64| {
        let eq = paper_trajectory(t);
        let (x, v, a) = (eq.position, eq.velocity, eq.acceleration);
        let c = inverse_kinematics(&m, &x).unwrap();
        let s = screw_motion(&m, &c, &v, &a).unwrap();
        ScrewSetpoint {
            angle: s.angle,
            rate: s.rate,
            acceleration: s.acceleration,
        }
    };
    let e0 = Vector3::new(2.0, -1.5, 1.0);
    let s0 = sp(0.0);
    // Start with error e0 and zero error rate.
    p.set_state(s0.angle - e0, s0.rate).unwrap();
    let mut worst: f64 = 0.0;
    let control_dt = 1e-3;
    for n in 0..2000 {
        let t = n as f64 * control_dt;
        let measured = ScrewState {
            angle: p.screw_angles(),
            rate: p.screw_rates(),
        };
        let out = computed_torque(&m, &measured, &sp(t), &gains, &Vector3::repeat(10.0)).unwrap();
        p.set_torque(out.torque);
        let expect = e0 * (1.0 + 25.0 * t) * (-25.0 * t).exp();
        worst = worst.max((out.position_error - expect).norm() / e0.norm());
        run(&mut p, control_dt);
    }
    let final_err = (sp(2.0).angle - p.screw_angles()).norm() / e0.norm();
    (worst, final_err)
}

/// A 1 kHz computed-torque controller with the paper's gains on the default plant
/// (self-locking on): the joint errors follow eq 32, ë + 50 ė + 625 e = 0, i.e.
/// e(t) = e0 (1 + 25 t) e^{−25 t} from rest error e0, along the whole eq 33 trajectory
/// (which lowers the platform under gravity for half of the time).
#[test]
fn computed_torque_tracks_with_eq32_errors_on_the_default_plant() {
    let (worst, final_err) = track_eq33(LockingMode::default());
    println!("hold: eq 32 deviation with a 1 kHz zero-order hold: {worst:.3e} of |e0|, final {final_err:.3e}");
    // The zero-order hold at 1 kHz is the only difference from the continuous eq 32.
    assert!(worst < 0.02, "worst relative deviation {worst}");
    // What is left after 2 s is the hold's tracking error on the moving setpoint.
    assert!(final_err < 1e-2, "{final_err}");
    let (worst_off, _) = track_eq33(LockingMode::Off);
    assert!(
        (worst - worst_off).abs() < 1e-12,
        "hold {worst} vs no lock {worst_off}"
    );
    // The strict one-way screw departs from the model whenever the model lowers a load
    // against a holding torque (documented in plant.rs): measured, not asserted.
    let (worst_power, final_power) = track_eq33(LockingMode::Power);
    println!("power: deviation {worst_power:.3e} of |e0|, final {final_power:.3e}");
}

#[test]
fn chest_static_force_at_50_mm() {
    let c = ChestModel::tsitlik(-0.115);
    assert!((c.force(0.05, 0.0) - 544.5).abs() < 1e-9);
    assert_eq!(c.force(-0.01, 1.0), 0.0);
    assert!((c.force_at(-0.165, 0.0) - 544.5).abs() < 1e-9);
    // Damping: 2.6 N·s/cm compressing, 3.6 N·s/cm recoiling.
    assert!((c.force(0.05, 0.1) - (544.5 + 26.0)).abs() < 1e-9);
    assert!((c.force(0.05, -0.1) - (544.5 - 36.0)).abs() < 1e-9);
    // Never pulls.
    assert_eq!(c.force(0.001, -10.0), 0.0);
}

/// Power balance with the chest, motor torque and friction, no lock: the mechanism's
/// energy change equals the work of the motors, the friction and the chest (computed as
/// F·ṗ in Cartesian space, independent of the τ = r J⁻ᵀ F mapping); the work the platform
/// does on the chest equals its stored elastic energy plus what it dissipated.
#[test]
fn chest_contact_power_balance() {
    let home = model().home_position();
    let chest = ChestModel::tsitlik(home.z + 0.005);
    let mut p = plant(PlantConfig {
        locking: LockingMode::Off,
        chest: Some(chest),
        mismatch: Mismatch::parse("viscous_friction=1e-6").unwrap(),
        end_stops: false,
        ..PlantConfig::default()
    });
    let (th, _) = screw_state_at(home + Vector3::new(0.0, 0.0, 0.01), Vector3::zeros());
    p.set_state(th, Vector3::zeros()).unwrap();
    let e0: Energy = p.energy();
    // Push down (negative torque lowers the nuts), then let the chest push back.
    let mut t = 0.0;
    let mut max_depth: f64 = 0.0;
    while t < 1.5 {
        let push = if t < 0.5 { -0.12 } else { 0.002 };
        p.set_torque(Vector3::repeat(push));
        run(&mut p, 0.001);
        t += 0.001;
        max_depth = max_depth.max(p.chest_depth().unwrap());
    }
    assert!(p.fault().is_none());
    assert!(max_depth > 0.02, "max depth {max_depth}");
    let e1 = p.energy();
    let w = p.works();
    let lhs = e1.mechanical() - e0.mechanical();
    let rhs = w.motor + w.friction + w.chest_on_platform;
    println!(
        "ΔE = {lhs:.6} J, works = {rhs:.6} J, motor {:.4} J, chest {:.4} J",
        w.motor, w.chest_on_platform
    );
    assert!(w.motor.abs() > 0.1);
    assert!((lhs - rhs).abs() < 1e-6 * w.motor.abs(), "{lhs} vs {rhs}");
    let on_chest = -w.chest_on_platform;
    let stored = e1.chest_elastic - e0.chest_elastic;
    assert!(w.chest_dissipated > 0.0);
    assert!(
        (on_chest - stored - w.chest_dissipated).abs() < 1e-6 * on_chest.abs().max(1e-3),
        "{on_chest} vs {stored} + {}",
        w.chest_dissipated
    );
    assert!(w.friction < 0.0);
}

#[test]
fn static_chest_torque_matches_a_virtual_work_balance() {
    // Holding still in the chest needs τ = G − r J⁻ᵀ F: with it the free acceleration is 0.
    let m = model();
    let home = m.home_position();
    let chest = ChestModel::tsitlik(home.z + 0.04);
    let mut p = plant(PlantConfig {
        locking: LockingMode::Off,
        chest: Some(chest),
        ..PlantConfig::default()
    });
    let pos = Vector3::new(0.01, 0.005, home.z);
    let th = screw_angles_at(&m, &pos).unwrap();
    p.set_state(th, Vector3::zeros()).unwrap();
    let f = chest.force_at(pos.z, 0.0);
    let c = inverse_kinematics(&m, &pos).unwrap();
    let j = cpr_model::jacobian::velocity_jacobian(&m, &c).unwrap();
    let tau_chest =
        j.try_inverse().unwrap().transpose() * Vector3::new(0.0, 0.0, f) * m.torque_per_nut_force;
    let g = dynamics_at_screw_state(&m, &th, &Vector3::zeros())
        .unwrap()
        .gravity;
    p.set_torque(g - tau_chest);
    assert!(p.free_acceleration().unwrap().norm() < 1e-6);
    // Virtual work: a small screw motion δθ does (k/r)(G − τ_c)·δθ ... = weight and chest
    // work along δp = J⁻¹ k δθ, so τ_chest·δθ·(k/r) = F·δp.
    let dth = Vector3::new(1e-3, -2e-3, 0.5e-3);
    let dp = j.try_inverse().unwrap() * (dth * m.nut_travel_per_radian);
    let lhs = tau_chest.dot(&dth) * m.nut_travel_per_radian / m.torque_per_nut_force;
    assert!((lhs - f * dp.z).abs() < 1e-9 * (f * dp.z).abs().max(1e-12));
    assert!(f > 350.0, "{f}");
}

/// The realistic plant's terms (friction with stiction, current-loop lag, torque ripple) and
/// a viscous chest on a mattress keep the power balance: ΔE = W_motor + W_friction + W_chest,
/// the motor's work counted with the torque it really applies.
#[test]
fn realistic_plant_keeps_the_power_balance_on_a_mattress() {
    let home = model().home_position();
    let chest = ChestModel::preset("viscous+mattress", home.z + 0.005).unwrap();
    let mut p = plant(PlantConfig {
        locking: LockingMode::Off,
        chest: Some(chest),
        mismatch: Mismatch::realistic(),
        end_stops: false,
        ..PlantConfig::default()
    });
    let (th, _) = screw_state_at(home + Vector3::new(0.0, 0.0, 0.01), Vector3::zeros());
    p.set_state(th, Vector3::zeros()).unwrap();
    let e0: Energy = p.energy();
    let mut t = 0.0;
    let mut max_depth: f64 = 0.0;
    while t < 1.5 {
        let push = if t < 0.5 { -0.15 } else { 0.002 };
        p.set_torque(Vector3::repeat(push));
        run(&mut p, 0.001);
        t += 0.001;
        max_depth = max_depth.max(p.chest_depth().unwrap());
    }
    assert!(p.fault().is_none());
    assert!(max_depth > 0.02, "max depth {max_depth}");
    let e1 = p.energy();
    let w = p.works();
    let lhs = e1.mechanical() - e0.mechanical();
    let rhs = w.motor + w.friction + w.chest_on_platform;
    println!(
        "ΔE = {lhs:.6} J, works = {rhs:.6} J, friction {:.4} J",
        w.friction
    );
    assert!(
        w.friction < -1e-3,
        "the realistic friction does work: {}",
        w.friction
    );
    assert!((lhs - rhs).abs() < 1e-6 * w.motor.abs(), "{lhs} vs {rhs}");
    // The chest and mattress store what they were given minus the chest's damping loss.
    let stored = e1.chest_elastic - e0.chest_elastic;
    let on_chest = -w.chest_on_platform;
    assert!(
        (on_chest - stored - w.chest_dissipated).abs() < 1e-6 * on_chest.abs().max(1e-3),
        "{on_chest} vs {stored} + {}",
        w.chest_dissipated
    );
}

#[test]
fn current_loop_lag_applies_63_percent_of_a_torque_step_after_its_time_constant() {
    let mismatch = Mismatch::realistic();
    let mut p = plant(PlantConfig {
        mismatch,
        ..PlantConfig::default()
    });
    p.set_torque(Vector3::repeat(0.1));
    let steps = (mismatch.current_lag_s / PLANT_DT).round() as usize;
    assert_eq!(steps, 4, "0.2 ms is 4 plant steps");
    for _ in 0..steps {
        p.step();
    }
    let expected = 0.1 * (1.0 - (-1.0f64).exp());
    assert!(
        (p.applied_torque()[0] - expected).abs() < 1e-12,
        "{}",
        p.applied_torque()[0]
    );
    // The ideal plant applies it at once.
    let mut q = plant(PlantConfig::default());
    q.set_torque(Vector3::repeat(0.1));
    assert_eq!(q.applied_torque(), Vector3::repeat(0.1));
}

#[test]
fn friction_has_stiction_near_rest_and_coulomb_plus_viscous_at_speed() {
    let m = Mismatch::realistic();
    let ws = PlantConfig::default().coulomb_velocity_scale;
    // At 400 rad/s (a 53 mm stroke at 102 /min): τ_C + b θ̇ = 0.01 + 0.008 N·m.
    assert!((m.friction_torque(400.0, ws) - 0.018).abs() < 1e-12);
    // Past the regularisation (2 ω_s) but below the Stribeck speed the dry friction is
    // above τ_C (stiction: 0.0138 N·m); well past it, τ_C alone.
    let dry = |w: f64| m.friction_torque(w, ws) - m.viscous_friction * w;
    assert!(dry(2.0 * ws) > 1.3 * m.coulomb_friction && dry(2.0 * ws) < m.stiction);
    assert!((dry(50.0) - m.coulomb_friction).abs() < 1e-12);
    // Odd in the rate: friction opposes motion either way.
    assert_eq!(m.friction_torque(-7.0, ws), -m.friction_torque(7.0, ws));
    assert_eq!(Mismatch::default().friction_torque(50.0, ws), 0.0);
    let parsed = Mismatch::parse("stiction=0.02,current_lag_s=1e-4,torque_ripple=0.05").unwrap();
    assert_eq!(
        (parsed.stiction, parsed.current_lag_s, parsed.torque_ripple),
        (0.02, 1e-4, 0.05)
    );
    let r = Mismatch::parse("platform_mass=1.1,realistic,stiction=0.03").unwrap();
    assert_eq!(r.platform_mass, 1.1);
    assert_eq!((r.coulomb_friction, r.stiction), (0.01, 0.03));
}
