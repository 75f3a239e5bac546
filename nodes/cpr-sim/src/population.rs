//! Many patients, one lock-step run each (`cpr-sim population`): the chests of
//! [`dct0040_sim::chest::population`], continuous CPR as `cpr-sim run --mode cpr`, each run
//! judged from the true plant state with [`crate::strokes`].
//!
//! Per patient: the strokes from the first ACTIVE status on, their depth below the locked
//! start position against the set depth (±1 mm), the rate between consecutive stroke bottoms
//! against the set rate (±1 /min), the peak chest force, the RMS joint tracking error of the
//! controller during compressions (every screw's position error of every controller state,
//! rad), and the static torque the patient needs at the set depth.
//!
//! Outcome, as the trajectory's chest probe (`cpr_cores::trajectory::probe`) decides it
//! before the first stroke, and as the strokes then went:
//! - **refused**: no stroke reached 20 mm — the probe refused the patient (its log line is
//!   [`PatientResult::probe`]: the force the set depth needs, the depth the robot can
//!   deliver), or something else stopped the run (a supervisor trip, in
//!   [`PatientResult::trips`]);
//! - **reduced**: the probe reduced the depth (`set_depth_m` below `requested_depth_m`), or
//!   more than [`REDUCED_FRACTION`] of the strokes fell more than 1 mm short of the set depth;
//! - **treated**: the others.
//!
//! Strokes are judged against the depth compressed at (`set_depth_m`, the reduced one for a
//! reduced patient).

use crate::strokes::{compressions_start, strokes};
use crate::SimOptions;
use cpr_model::dynamics::static_torque;
use dct0040_sim::ChestModel;
use nalgebra::Vector3;

/// Fraction of short strokes (> 1 mm short of the set depth) that makes a patient `reduced`.
pub const REDUCED_FRACTION: f64 = 0.05;

/// What happened to one patient.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Treated,
    Reduced,
    Refused,
}

impl Outcome {
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Treated => "treated",
            Outcome::Reduced => "reduced",
            Outcome::Refused => "refused",
        }
    }
}

/// One patient's run.
#[derive(Debug, Clone, PartialEq)]
pub struct PatientResult {
    pub index: usize,
    pub chest: ChestModel,
    /// The depth asked for (the trajectory's `depth`, m).
    pub requested_depth_m: f64,
    /// The depth compressed at (m): the requested one, or the chest probe's reduced one.
    pub set_depth_m: f64,
    pub set_rate_per_min: f64,
    /// Depth of each stroke below the start position (m).
    pub depths: Vec<f64>,
    /// Rate between consecutive stroke bottoms (1/min).
    pub rates: Vec<f64>,
    pub peak_force_n: f64,
    /// RMS of the controller's joint position errors during compressions (rad).
    pub tracking_rms_rad: f64,
    /// Nut travel per screw radian (m/rad): the tracking error as nut travel.
    pub nut_m_per_rad: f64,
    /// Largest screw torque holding the platform statically at the set depth (N·m): gravity
    /// and the chest's elastic force (unsoftened), no inertia or damping.
    pub static_torque_nm: f64,
    /// The supervisor's trips: time (s) and reason.
    pub trips: Vec<(f64, String)>,
    /// The chest probe's verdict (the trajectory's log line), if it ran.
    pub probe: Option<String>,
    pub outcome: Outcome,
}

impl PatientResult {
    pub fn depths_within_1mm(&self) -> usize {
        self.depths
            .iter()
            .filter(|d| (**d - self.set_depth_m).abs() <= 1e-3 + 1e-12)
            .count()
    }

    pub fn rates_within_1(&self) -> usize {
        self.rates
            .iter()
            .filter(|r| (**r - self.set_rate_per_min).abs() <= 1.0)
            .count()
    }

    /// Why the patient was not treated as asked: the first supervisor trip, else the chest
    /// probe's line when it reduced or refused; empty otherwise.
    pub fn why(&self) -> String {
        if let Some((t, why)) = self.trips.first() {
            return format!("{t:.3} s: {why}");
        }
        match (&self.probe, self.outcome) {
            (Some(line), Outcome::Reduced | Outcome::Refused) => line.clone(),
            _ => String::new(),
        }
    }

    pub fn short_strokes(&self) -> usize {
        self.depths
            .iter()
            .filter(|d| **d < self.set_depth_m - 1e-3)
            .count()
    }
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let m = values.iter().sum::<f64>() / n;
    let v = values.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Runs patient `index` with chest `chest` (its contact height is the run's) on `base`.
pub fn run_patient(
    base: &SimOptions,
    index: usize,
    chest: ChestModel,
) -> Result<PatientResult, String> {
    let mut options = base.clone();
    options.chest_model = chest;
    let chest = options
        .chest_at_height()
        .ok_or("the population runs need a chest (mode cpr)")?;
    let world = crate::World::new(options)?;
    let model = *world.model();
    let trace = world.run()?;
    let peak_force_n = trace
        .samples
        .iter()
        .map(|s| s.chest_force)
        .fold(0.0, f64::max);
    let settings = |s: &cpr_msgs::CprStatus| (s.set_depth_m, s.set_rate_per_min);
    // The first status carries the settings as asked (the probe runs before ACTIVE).
    let (requested_depth_m, set_rate_per_min) = trace
        .statuses
        .first()
        .map(|(_, s)| settings(s))
        .or_else(|| trace.last_status().map(settings))
        .unwrap_or((f64::NAN, f64::NAN));
    // After the probe: the last ACTIVE status carries the depth compressed at.
    let set_depth_m = trace
        .statuses
        .iter()
        .rfind(|(_, s)| s.phase == "ACTIVE")
        .map_or(requested_depth_m, |(_, s)| s.set_depth_m);
    let probe = trace
        .logs
        .iter()
        .find(|l| l.text.contains("chest probe: ") && !l.text.contains("pressing"))
        .map(|l| l.text.clone());
    let mut result = PatientResult {
        index,
        chest,
        requested_depth_m,
        set_depth_m,
        set_rate_per_min,
        depths: Vec::new(),
        rates: Vec::new(),
        peak_force_n,
        tracking_rms_rad: f64::NAN,
        nut_m_per_rad: model.nut_travel_per_radian,
        static_torque_nm: f64::NAN,
        trips: trace.trips.clone(),
        probe,
        outcome: Outcome::Refused,
    };
    let Some((t_start, start_z)) = compressions_start(&trace) else {
        return Ok(result);
    };
    let start = trace
        .samples
        .iter()
        .find(|s| s.t >= t_start)
        .map(|s| s.position)
        .unwrap_or_else(|| Vector3::new(0.0, 0.0, start_z));
    let bottom = Vector3::new(start.x, start.y, start_z - set_depth_m);
    result.static_torque_nm = static_torque(
        &model,
        &bottom,
        &Vector3::new(0.0, 0.0, chest.elastic_force(chest.depth(bottom.z))),
    )
    .map_or(f64::NAN, |tau| tau.amax());
    let samples: Vec<_> = trace
        .samples
        .iter()
        .filter(|s| s.t >= t_start)
        .copied()
        .collect();
    let found = strokes(&samples, start_z);
    result.depths = found.iter().map(|s| s.depth).collect();
    result.rates = found
        .windows(2)
        .map(|w| 60.0 / (w[1].descent_time - w[0].descent_time))
        .collect();
    let errors: Vec<f64> = trace
        .controller_states
        .iter()
        .filter(|(t, _)| *t >= t_start)
        .flat_map(|(_, c)| c.position_error.iter().copied())
        .collect();
    if !errors.is_empty() {
        result.tracking_rms_rad =
            (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    }
    result.outcome = if result.depths.is_empty() {
        Outcome::Refused
    } else if result.set_depth_m < result.requested_depth_m
        || result.short_strokes() as f64 > REDUCED_FRACTION * result.depths.len() as f64
    {
        Outcome::Reduced
    } else {
        Outcome::Treated
    };
    Ok(result)
}

/// The population's summary (one JSON object; `cpr-sim population --json` prints it).
pub fn summary(results: &[PatientResult]) -> serde_json::Value {
    let strokes: usize = results.iter().map(|r| r.depths.len()).sum();
    let within: usize = results.iter().map(|r| r.depths_within_1mm()).sum();
    let intervals: usize = results.iter().map(|r| r.rates.len()).sum();
    let rate_within: usize = results.iter().map(|r| r.rates_within_1()).sum();
    let count = |o: Outcome| results.iter().filter(|r| r.outcome == o).count();
    let fraction = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let tracking = median(
        results
            .iter()
            .map(|r| r.tracking_rms_rad)
            .filter(|x| x.is_finite())
            .collect(),
    );
    serde_json::json!({
        "patients": results.len(),
        "strokes": strokes,
        "strokes_depth_within_1mm": fraction(within, strokes),
        "strokes_rate_within_1": fraction(rate_within, intervals),
        "treated": count(Outcome::Treated),
        "reduced": count(Outcome::Reduced),
        "refused": count(Outcome::Refused),
        "tracking_rms_nut_mm": results.first().map(|r| tracking * r.nut_m_per_rad * 1e3).filter(|x| x.is_finite()),
        "tripped": results.iter().filter(|r| !r.trips.is_empty()).count(),
        "tracking_rms_rad": if tracking.is_finite() { serde_json::json!(tracking) } else { serde_json::Value::Null },
        "peak_force_n": results.iter().map(|r| r.peak_force_n).fold(0.0, f64::max),
        "reduced_patients": results.iter().filter(|r| r.outcome == Outcome::Reduced).map(|r| r.index).collect::<Vec<_>>(),
        "refused_patients": results.iter().filter(|r| r.outcome == Outcome::Refused).map(|r| r.index).collect::<Vec<_>>(),
    })
}

/// The per-patient table as CSV (header line first; SI units in the column names).
pub fn csv(results: &[PatientResult]) -> String {
    let mut out = String::from(
        "patient,beta_n_per_m,gamma_n_per_m2,damping_growth_per_m,softening_loss,mattress_n_per_m,\
         strokes,depth_mean_m,depth_sd_m,depth_min_m,depth_max_m,depth_within_1mm,\
         rate_mean_per_min,rate_within_1,peak_force_n,tracking_rms_rad,static_torque_nm,set_depth_m,outcome,why\n",
    );
    for r in results {
        let (dm, ds) = mean_sd(&r.depths);
        let (rm, _) = mean_sd(&r.rates);
        let min = r.depths.iter().copied().fold(f64::NAN, f64::min);
        let max = r.depths.iter().copied().fold(f64::NAN, f64::max);
        let c = &r.chest;
        out.push_str(&format!(
            "{},{:.1},{:.0},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{},{:.3},{},{:.1},{:.3e},{:.4},{:.4},{},\"{}\"\n",
            r.index,
            c.linear_n_per_m,
            c.quadratic_n_per_m2,
            c.damping_growth_per_m,
            c.softening.loss,
            c.mattress_n_per_m.map_or(String::new(), |k| k.to_string()),
            r.depths.len(),
            dm,
            ds,
            min,
            max,
            r.depths_within_1mm(),
            rm,
            r.rates_within_1(),
            r.peak_force_n,
            r.tracking_rms_rad,
            r.static_torque_nm,
            r.set_depth_m,
            r.outcome.label(),
            r.why().replace('"', "'"),
        ));
    }
    out
}
