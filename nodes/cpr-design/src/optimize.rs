//! Architecture optimisation (Section IV-C): a regular grid over the design space evaluated in
//! parallel, then differential evolution refining the grid's best designs.
//!
//! Everything is deterministic: the grid's ties are broken by grid index, and the DE uses a
//! fixed seed, generates all trial vectors sequentially and only evaluates them in parallel.

use crate::design::{evaluate, Design, Evaluation, LOWER, REFERENCE_HALF_STROKE, UPPER};
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::fmt;

/// Grid steps of a/S, b/S, l/S and α (degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    pub steps: [f64; 4],
}

/// Largest grid accepted (about an hour of work on two cores).
pub const MAX_GRID_DESIGNS: usize = 200_000_000;

impl GridSpec {
    /// The paper's grid: 0.5, 0.5, 0.5, 15° (10 × 10 × 9 × 7 = 6300 designs).
    pub const PAPER: GridSpec = GridSpec {
        steps: [0.5, 0.5, 0.5, 15.0],
    };
    /// A fine grid: 0.1, 0.1, 0.1, 3° (46 × 46 × 41 × 31 = 2 689 396 designs).
    pub const FINE: GridSpec = GridSpec {
        steps: [0.1, 0.1, 0.1, 3.0],
    };

    /// Parses `paper`, `fine` or four comma-separated steps `da,db,dl,dalpha_deg`.
    pub fn parse(text: &str) -> Result<GridSpec, String> {
        match text.trim() {
            "paper" => return Ok(GridSpec::PAPER),
            "fine" => return Ok(GridSpec::FINE),
            _ => {}
        }
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            return Err(format!(
                "'{text}' is not paper, fine or four comma-separated steps a/S,b/S,l/S,alpha_deg"
            ));
        }
        let mut steps = [0.0; 4];
        for (i, part) in parts.iter().enumerate() {
            let v: f64 = part.parse().map_err(|_| {
                format!(
                    "step '{part}' of {} is not a number",
                    crate::design::VARIABLE_NAMES[i]
                )
            })?;
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "step {v} of {} must be a finite number > 0",
                    crate::design::VARIABLE_NAMES[i]
                ));
            }
            steps[i] = v;
        }
        let spec = GridSpec { steps };
        let n = spec.len_checked();
        match n {
            Some(n) if n <= MAX_GRID_DESIGNS => Ok(spec),
            _ => Err(format!(
                "steps '{text}' give more than {MAX_GRID_DESIGNS} designs; use larger steps"
            )),
        }
    }

    /// The values of variable `i`: LOWER + k·step up to UPPER (rounded to 1e-9).
    pub fn axis(&self, i: usize) -> Vec<f64> {
        let count = self.axis_len(i);
        (0..count)
            .map(|k| {
                let v = LOWER[i] + k as f64 * self.steps[i];
                ((v * 1e9).round() / 1e9).min(UPPER[i])
            })
            .collect()
    }

    fn axis_len(&self, i: usize) -> usize {
        let span = (UPPER[i] - LOWER[i]) / self.steps[i];
        (span + 1e-9).floor().min(1e12) as usize + 1
    }

    fn len_checked(&self) -> Option<usize> {
        (0..4).try_fold(1usize, |acc, i| acc.checked_mul(self.axis_len(i)))
    }

    /// Number of grid designs.
    pub fn len(&self) -> usize {
        self.len_checked().unwrap_or(usize::MAX)
    }

    pub fn is_empty(&self) -> bool {
        false
    }
}

impl fmt::Display for GridSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == GridSpec::PAPER {
            write!(f, "paper")
        } else if *self == GridSpec::FINE {
            write!(f, "fine")
        } else {
            let s = self.steps;
            write!(f, "{},{},{},{}", s[0], s[1], s[2], s[3])
        }
    }
}

/// The grid's designs, addressable by index (α fastest, then l, b, a).
pub struct Grid {
    pub spec: GridSpec,
    axes: [Vec<f64>; 4],
}

impl Grid {
    pub fn new(spec: GridSpec) -> Grid {
        Grid {
            spec,
            axes: [0, 1, 2, 3].map(|i| spec.axis(i)),
        }
    }

    pub fn len(&self) -> usize {
        self.axes.iter().map(Vec::len).product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn axes(&self) -> &[Vec<f64>; 4] {
        &self.axes
    }

    pub fn design(&self, index: usize) -> Design {
        let mut rest = index;
        let mut v = [0.0; 4];
        for i in (0..4).rev() {
            let n = self.axes[i].len();
            v[i] = self.axes[i][rest % n];
            rest /= n;
        }
        Design::from_array(v)
    }
}

/// A minimum usable cylinder, in units of S (for a fixed actuator stroke).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Requirement {
    pub min_radius_over_s: f64,
    pub min_height_over_s: f64,
}

impl Requirement {
    pub fn accepts(&self, e: &Evaluation) -> bool {
        e.radius_over_s() >= self.min_radius_over_s && e.height_over_s() >= self.min_height_over_s
    }
}

/// Evaluates a design dimensionlessly, applying an optional requirement.
pub fn evaluate_design(design: &Design, requirement: Option<&Requirement>) -> Option<Evaluation> {
    let e = evaluate(design, REFERENCE_HALF_STROKE).ok()?;
    match requirement {
        Some(r) if !r.accepts(&e) => None,
        _ => Some(e),
    }
}

/// A ranked grid design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranked {
    pub objective: f64,
    pub index: usize,
    pub evaluation: Evaluation,
}

/// Number of best designs kept per weight (they seed the DE).
pub const TOP_K: usize = 8;

/// What the grid gives for one weight w_c.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightOutcome {
    pub wc: f64,
    /// Best designs, best first.
    pub top: Vec<Ranked>,
    /// Grid designs with an objective strictly above the paper design's.
    pub better_than_paper: usize,
}

/// Grid search results for several weights at once (one pass over the grid).
#[derive(Debug, Clone, PartialEq)]
pub struct GridOutcome {
    pub spec: GridSpec,
    pub designs_evaluated: usize,
    pub feasible: usize,
    pub weights: Vec<WeightOutcome>,
    /// The paper's design, evaluated alone.
    pub paper: Option<Evaluation>,
    pub elapsed_s: f64,
}

#[derive(Clone)]
struct Accumulator {
    evaluated: usize,
    feasible: usize,
    top: Vec<Vec<Ranked>>,
    better: Vec<usize>,
}

/// Objectives are compared on a 1e-9 grid: designs that differ only by rounding noise (e.g.
/// the same a − b, see [`canonical`]) tie, and ties go to the lower grid index (smaller a/S).
pub fn objective_key(objective: f64) -> i64 {
    (objective * 1e9).round() as i64
}

fn better(a: &Ranked, b: &Ranked) -> bool {
    let (ka, kb) = (objective_key(a.objective), objective_key(b.objective));
    ka > kb || (ka == kb && a.index < b.index)
}

/// The objective depends on a and b only through a − b: μ of J_oh (eq 16) has the moment
/// columns (b_i × l_i0)/b = u_i × l_i0, the leg directions depend on p + b_i − a_i =
/// p − (a − b) u_i, and eq 18 on a − b. Of the equivalent designs this returns the one with
/// the smaller of a/S, b/S at its lower bound 0.5 (the paper's choice, b/S = 0.5), if that
/// stays within the bounds.
pub fn canonical(design: &Design) -> Design {
    let offset = design.a_over_s - design.b_over_s;
    let (a, b) = if offset >= 0.0 {
        (LOWER[1] + offset, LOWER[1])
    } else {
        (LOWER[0], LOWER[0] - offset)
    };
    let candidate = Design {
        a_over_s: a,
        b_over_s: b,
        ..*design
    };
    if candidate.within_bounds() {
        candidate
    } else {
        *design
    }
}

fn insert_top(top: &mut Vec<Ranked>, candidate: Ranked) {
    if top.len() == TOP_K && !better(&candidate, &top[TOP_K - 1]) {
        return;
    }
    let at = top
        .iter()
        .position(|t| better(&candidate, t))
        .unwrap_or(top.len());
    top.insert(at, candidate);
    top.truncate(TOP_K);
}

impl Accumulator {
    fn new(weights: usize) -> Accumulator {
        Accumulator {
            evaluated: 0,
            feasible: 0,
            top: vec![Vec::new(); weights],
            better: vec![0; weights],
        }
    }

    fn merge(mut self, other: Accumulator) -> Accumulator {
        self.evaluated += other.evaluated;
        self.feasible += other.feasible;
        for (w, top) in other.top.into_iter().enumerate() {
            for r in top {
                insert_top(&mut self.top[w], r);
            }
            self.better[w] += other.better[w];
        }
        self
    }
}

/// Evaluates every grid design (in parallel on all cores) for every weight in `wcs`.
pub fn grid_search(
    spec: GridSpec,
    wcs: &[f64],
    requirement: Option<&Requirement>,
    progress: &ProgressBar,
) -> GridOutcome {
    let start = std::time::Instant::now();
    let grid = Grid::new(spec);
    let n = grid.len();
    let paper = evaluate_design(&Design::PAPER, requirement);
    let paper_objectives: Vec<f64> = wcs
        .iter()
        .map(|&wc| paper.map(|e| e.objective(wc)).unwrap_or(f64::NEG_INFINITY))
        .collect();
    const CHUNK: usize = 2048;
    let chunks = n.div_ceil(CHUNK);
    progress.set_length(n as u64);
    let acc = (0..chunks)
        .into_par_iter()
        .map(|chunk| {
            let mut acc = Accumulator::new(wcs.len());
            let end = ((chunk + 1) * CHUNK).min(n);
            for index in chunk * CHUNK..end {
                acc.evaluated += 1;
                let Some(e) = evaluate_design(&grid.design(index), requirement) else {
                    continue;
                };
                acc.feasible += 1;
                for (w, &wc) in wcs.iter().enumerate() {
                    let objective = e.objective(wc);
                    if objective_key(objective) > objective_key(paper_objectives[w]) {
                        acc.better[w] += 1;
                    }
                    insert_top(
                        &mut acc.top[w],
                        Ranked {
                            objective,
                            index,
                            evaluation: e,
                        },
                    );
                }
            }
            progress.inc((end - chunk * CHUNK) as u64);
            acc
        })
        .reduce(|| Accumulator::new(wcs.len()), Accumulator::merge);
    let weights = wcs
        .iter()
        .enumerate()
        .map(|(w, &wc)| WeightOutcome {
            wc,
            top: acc.top[w].clone(),
            better_than_paper: acc.better[w],
        })
        .collect();
    GridOutcome {
        spec,
        designs_evaluated: acc.evaluated,
        feasible: acc.feasible,
        weights,
        paper,
        elapsed_s: start.elapsed().as_secs_f64(),
    }
}

/// Settings of the differential evolution (DE/rand/1/bin on the normalised box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeSettings {
    pub population: usize,
    pub generations: usize,
    /// Differential weight F.
    pub weight: f64,
    /// Crossover probability CR.
    pub crossover: f64,
    pub seed: u64,
}

impl Default for DeSettings {
    fn default() -> Self {
        DeSettings {
            population: 32,
            generations: 150,
            weight: 0.6,
            crossover: 0.9,
            seed: 0x5EED_C0DE_2007_0001,
        }
    }
}

/// SplitMix64: small, fast, and the same on every platform.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.uniform() * n as f64) as usize % n
    }
}

fn to_unit(d: &Design) -> [f64; 4] {
    let v = d.to_array();
    [0, 1, 2, 3].map(|i| (v[i] - LOWER[i]) / (UPPER[i] - LOWER[i]))
}

fn from_unit(u: &[f64; 4]) -> Design {
    Design::from_array(
        [0, 1, 2, 3].map(|i| LOWER[i] + u[i].clamp(0.0, 1.0) * (UPPER[i] - LOWER[i])),
    )
}

/// Result of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    pub objective: f64,
    pub evaluation: Evaluation,
    pub evaluations: usize,
    pub elapsed_s: f64,
}

/// Differential evolution over the whole design box, seeded with `seeds` (the grid's best),
/// the rest of the population uniform. Returns the best feasible design found (at least as
/// good as the best seed), or `None` if nothing feasible was ever found.
pub fn refine(
    seeds: &[Design],
    wc: f64,
    requirement: Option<&Requirement>,
    settings: &DeSettings,
    progress: &ProgressBar,
) -> Option<Refined> {
    let start = std::time::Instant::now();
    let mut rng = Rng(settings.seed);
    let np = settings.population.max(4);
    let score = |u: &[f64; 4]| -> (f64, Option<Evaluation>) {
        match evaluate_design(&from_unit(u), requirement) {
            Some(e) => (e.objective(wc), Some(e)),
            None => (f64::NEG_INFINITY, None),
        }
    };
    let mut population: Vec<[f64; 4]> = seeds.iter().take(np).map(to_unit).collect();
    while population.len() < np {
        population.push([0; 4].map(|_| rng.uniform()));
    }
    let mut scores: Vec<(f64, Option<Evaluation>)> = population.par_iter().map(score).collect();
    let mut evaluations = np;
    progress.set_length(settings.generations as u64);
    for _ in 0..settings.generations {
        let trials: Vec<[f64; 4]> = (0..np)
            .map(|i| {
                let mut pick = || loop {
                    let k = rng.below(np);
                    if k != i {
                        break k;
                    }
                };
                let (r1, mut r2, mut r3) = (pick(), pick(), pick());
                while r2 == r1 {
                    r2 = pick();
                }
                while r3 == r1 || r3 == r2 {
                    r3 = pick();
                }
                let forced = rng.below(4);
                let mut trial = population[i];
                for (j, t) in trial.iter_mut().enumerate() {
                    if j == forced || rng.uniform() < settings.crossover {
                        let v = population[r1][j]
                            + settings.weight * (population[r2][j] - population[r3][j]);
                        // Bounce back into the box halfway to the violated bound.
                        *t = if v < 0.0 {
                            0.5 * population[r1][j]
                        } else if v > 1.0 {
                            0.5 * (1.0 + population[r1][j])
                        } else {
                            v
                        };
                    }
                }
                trial
            })
            .collect();
        let trial_scores: Vec<(f64, Option<Evaluation>)> = trials.par_iter().map(score).collect();
        evaluations += np;
        for i in 0..np {
            if trial_scores[i].0 >= scores[i].0 {
                population[i] = trials[i];
                scores[i] = trial_scores[i];
            }
        }
        progress.inc(1);
    }
    let (best, _) = scores
        .iter()
        .enumerate()
        .filter(|(_, s)| s.1.is_some())
        .fold((None::<usize>, f64::NEG_INFINITY), |(b, bo), (i, s)| {
            if s.0 > bo {
                (Some(i), s.0)
            } else {
                (b, bo)
            }
        });
    let i = best?;
    let (mut objective, mut evaluation) = (scores[i].0, scores[i].1?);
    // Report the canonical member of the a − b family when it is as good.
    if let Some(e) = evaluate_design(&canonical(&evaluation.design), requirement) {
        if objective_key(e.objective(wc)) >= objective_key(objective) {
            (objective, evaluation) = (e.objective(wc), e);
        }
    }
    Some(Refined {
        objective,
        evaluation,
        evaluations,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// The complete optimisation for one weight: grid best, refined best and the paper design.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    pub wc: f64,
    pub grid_best: Option<Ranked>,
    pub refined: Option<Refined>,
    pub paper: Option<Evaluation>,
    /// 1 + grid designs better than the paper's (None if the paper design is infeasible).
    pub paper_rank: Option<usize>,
}

impl Optimum {
    /// The best design found: the refined one if it is at least as good as the grid's best.
    pub fn best(&self) -> Option<(f64, Evaluation)> {
        match (&self.grid_best, &self.refined) {
            (Some(g), Some(r)) if objective_key(r.objective) > objective_key(g.objective) => {
                Some((r.objective, r.evaluation))
            }
            (Some(g), _) => Some((g.objective, g.evaluation)),
            (None, Some(r)) => Some((r.objective, r.evaluation)),
            (None, None) => None,
        }
    }
}

/// Grid search for all weights, then DE per weight (unless `refine_with` is `None`).
pub fn optimize(
    spec: GridSpec,
    wcs: &[f64],
    requirement: Option<&Requirement>,
    refine_with: Option<&DeSettings>,
    progress: &dyn Fn(&str) -> ProgressBar,
) -> (GridOutcome, Vec<Optimum>) {
    let bar = progress("grid");
    let outcome = grid_search(spec, wcs, requirement, &bar);
    bar.finish_and_clear();
    let optima = outcome
        .weights
        .iter()
        .map(|w| {
            let refined = refine_with.and_then(|settings| {
                let seeds: Vec<Design> = w.top.iter().map(|r| r.evaluation.design).collect();
                let bar = progress(&format!("DE wc={}", w.wc));
                let r = refine(&seeds, w.wc, requirement, settings, &bar);
                bar.finish_and_clear();
                r
            });
            Optimum {
                wc: w.wc,
                grid_best: w.top.first().copied(),
                refined,
                paper: outcome.paper,
                paper_rank: outcome.paper.map(|_| w.better_than_paper + 1),
            }
        })
        .collect();
    (outcome, optima)
}
