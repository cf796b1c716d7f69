//! The modified genetic algorithm.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::operators::{argmin, better, evaluate, mutate, same, tournament};
use crate::{Bounds, GaConfig, GaError};

/// BLX-α blend parameter of the first child of a crossover: each gene is
/// uniform on the parents' interval widened by `α` times its length on each side.
pub const BLX_ALPHA: f64 = 0.5;

/// Exponent `b` of the mutation annealing `σ_t = σ_0 (1 − t/T)^b` (after
/// Michalewicz's non-uniform mutation).
pub const MUTATION_DECAY: f64 = 2.0;

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// `max_generations` generations were run.
    Generations,
    /// The best value reached `target`.
    Target,
    /// `stall_generations` generations passed without improvement.
    Stall,
}

/// Outcome of [`minimize`] or [`Ga::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct GaResult {
    /// Best individual found (inside the bounds).
    pub best: Vec<f64>,
    /// Its objective value (NaN reported by the objective counts as `+inf`).
    pub best_value: f64,
    /// Generations run.
    pub generations: usize,
    /// Objective evaluations made.
    pub evaluations: usize,
    /// Why the run stopped.
    pub stop: StopReason,
    /// Best value after each generation (`history.len() == generations`).
    pub history: Vec<f64>,
}

/// Minimises `objective` over `bounds` with the modGA.
///
/// `seeds` (at most `population`, each clamped into the box) start the initial
/// population; the rest is uniform random. The objective's NaN counts as `+inf`.
///
/// # Errors
/// [`GaError::ConfigDimension`], [`GaError::TooManySeeds`],
/// [`GaError::SeedDimension`] or [`GaError::NonFiniteSeed`].
pub fn minimize<F>(
    objective: F,
    bounds: &Bounds,
    config: &GaConfig,
    seeds: &[Vec<f64>],
) -> Result<GaResult, GaError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    Ok(Ga::new(objective, bounds, config, seeds)?.run())
}

/// A step-wise modGA: [`Ga::new`] evaluates the initial population, each
/// [`Ga::step`] runs one generation, [`Ga::run`] steps until a stop criterion.
///
/// Population layout after a step: the first [`Ga::survivor_count`]
/// individuals are the distinct survivors (the elite first), then the offspring.
pub struct Ga<F> {
    objective: F,
    bounds: Bounds,
    config: GaConfig,
    rng: ChaCha8Rng,
    dim: usize,
    /// Gaussian standard deviation per gene at generation 0.
    sigma0: Vec<f64>,
    /// Per-gene tolerance under which two genes are the same.
    same_tol: Vec<f64>,
    pop: Vec<f64>,
    values: Vec<f64>,
    next: Vec<f64>,
    next_values: Vec<f64>,
    available: Vec<usize>,
    survivors: Vec<usize>,
    n_survivors: usize,
    best: usize,
    generation: usize,
    evaluations: usize,
    history: Vec<f64>,
    stall_ref: f64,
    stall_count: usize,
}

impl<F> std::fmt::Debug for Ga<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ga")
            .field("generation", &self.generation)
            .field("evaluations", &self.evaluations)
            .field("best_value", &self.best_value())
            .finish_non_exhaustive()
    }
}

impl<F> Ga<F>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    /// Builds the initial population (seeds clamped into the box, then uniform
    /// random individuals) and evaluates it.
    ///
    /// # Errors
    /// As [`minimize`].
    pub fn new(
        objective: F,
        bounds: &Bounds,
        config: &GaConfig,
        seeds: &[Vec<f64>],
    ) -> Result<Self, GaError> {
        let dim = bounds.dim();
        if config.dim() != dim {
            return Err(GaError::ConfigDimension {
                config: config.dim(),
                bounds: dim,
            });
        }
        let params = config.params();
        let p = params.population;
        if seeds.len() > p {
            return Err(GaError::TooManySeeds {
                seeds: seeds.len(),
                population: p,
            });
        }
        for (index, s) in seeds.iter().enumerate() {
            if s.len() != dim {
                return Err(GaError::SeedDimension {
                    index,
                    expected: dim,
                    found: s.len(),
                });
            }
            if let Some((gene, &value)) = s.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(GaError::NonFiniteSeed { index, gene, value });
            }
        }
        let widths: Vec<f64> = (0..dim).map(|i| bounds.width(i)).collect();
        let mut ga = Self {
            objective,
            bounds: bounds.clone(),
            config: config.clone(),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            dim,
            sigma0: widths.iter().map(|w| w * params.mutation_scale).collect(),
            same_tol: widths
                .iter()
                .map(|w| w * params.distinct_tolerance)
                .collect(),
            pop: Vec::with_capacity(p * dim),
            values: vec![f64::INFINITY; p],
            next: vec![0.0; p * dim],
            next_values: vec![f64::INFINITY; p],
            available: Vec::with_capacity(p),
            survivors: Vec::with_capacity(p),
            n_survivors: 0,
            best: 0,
            generation: 0,
            evaluations: 0,
            history: Vec::with_capacity(params.max_generations.min(1 << 16)),
            stall_ref: f64::INFINITY,
            stall_count: 0,
        };
        for s in seeds {
            let start = ga.pop.len();
            ga.pop.extend_from_slice(s);
            ga.bounds.clamp(&mut ga.pop[start..]);
        }
        for _ in seeds.len()..p {
            for i in 0..dim {
                let u: f64 = ga.rng.random();
                let (lo, hi) = (ga.bounds.lower()[i], ga.bounds.upper()[i]);
                ga.pop.push((lo + u * (hi - lo)).min(hi));
            }
        }
        evaluate(&ga.objective, &ga.pop, &mut ga.values, dim, params.parallel);
        ga.evaluations = p;
        ga.best = argmin(&ga.values);
        ga.stall_ref = ga.best_value();
        Ok(ga)
    }

    /// Runs one generation:
    ///
    /// 1. survivors: the best individual, then tournament winners drawn without
    ///    replacement, each kept only if distinct from those already kept, until
    ///    `p − r` survivors or the population is exhausted;
    /// 2. `r` offspring: tournament-selected parent pairs; with probability
    ///    `crossover_rate` the first child is a BLX-α blend and the second
    ///    Michalewicz's heuristic crossover `x_b + u (x_b − x_w)` (`x_b` the
    ///    better parent, `u` uniform in `[0, 1)`), otherwise copies of the
    ///    parents; then Gaussian mutation per gene with probability
    ///    `mutation_rate` and standard deviation
    ///    `mutation_scale · width · (1 − t/T)²`, reflected into the box; an
    ///    offspring equal to a parent gets one gene mutated;
    /// 3. if fewer than `p − r` distinct survivors exist, the shortfall is filled
    ///    with uniform random immigrants;
    /// 4. offspring and immigrants are evaluated (in parallel if asked).
    pub fn step(&mut self) {
        let s = self.select_survivors();
        self.breed_offspring(s);
        self.add_immigrants(s);
        self.evaluate_next(s);
    }

    /// Step 1 of [`Ga::step`]: copies the distinct survivors into the front of the next
    /// population and returns how many there are.
    fn select_survivors(&mut self) -> usize {
        let params = self.config.params();
        let (p, d) = (params.population, self.dim);
        let want = p - params.replaced;
        let k = params.tournament;

        self.available.clear();
        self.available.extend(0..p);
        self.available.swap_remove(self.best);
        self.survivors.clear();
        self.survivors.push(self.best);
        while self.survivors.len() < want && !self.available.is_empty() {
            let n = self.available.len();
            let mut win = self.rng.random_range(0..n);
            for _ in 1..k {
                let c = self.rng.random_range(0..n);
                if better(&self.values, self.available[c], self.available[win]) {
                    win = c;
                }
            }
            let w = self.available.swap_remove(win);
            let x = &self.pop[w * d..(w + 1) * d];
            let is_new = self
                .survivors
                .iter()
                .all(|&s| !same(x, &self.pop[s * d..(s + 1) * d], &self.same_tol));
            if is_new {
                self.survivors.push(w);
            }
        }
        let s = self.survivors.len();
        for (slot, &w) in self.survivors.iter().enumerate() {
            self.next[slot * d..(slot + 1) * d].copy_from_slice(&self.pop[w * d..(w + 1) * d]);
            self.next_values[slot] = self.values[w];
        }
        s
    }

    /// Step 2 of [`Ga::step`]: the `r` offspring after the `s` survivors, bred by crossover and
    /// mutation.
    fn breed_offspring(&mut self, s: usize) {
        let params = self.config.params();
        let (p, d) = (params.population, self.dim);
        let k = params.tournament;
        let t = self.generation as f64;
        let horizon = params.max_generations as f64;
        let decay = if params.max_generations == 0 {
            1.0
        } else {
            (1.0 - t / horizon).max(0.0).powf(MUTATION_DECAY)
        };
        let r = params.replaced;
        let mut c = 0;
        while c < r {
            let a = tournament(&mut self.rng, &self.values, p, k);
            let b = tournament(&mut self.rng, &self.values, p, k);
            let pa = &self.pop[a * d..(a + 1) * d];
            let pb = &self.pop[b * d..(b + 1) * d];
            let two = c + 1 < r;
            let (c1, rest) = self.next[(s + c) * d..].split_at_mut(d);
            c1.copy_from_slice(pa);
            let c2 = if two {
                let c2 = &mut rest[..d];
                c2.copy_from_slice(pb);
                Some(c2)
            } else {
                None
            };
            let cross = self.rng.random::<f64>() < params.crossover_rate;
            let mut c2 = c2;
            if cross {
                // Child 1: BLX-α, gene by gene.
                for i in 0..d {
                    let (lo, hi) = if pa[i] <= pb[i] {
                        (pa[i], pb[i])
                    } else {
                        (pb[i], pa[i])
                    };
                    let ext = BLX_ALPHA * (hi - lo);
                    let u: f64 = self.rng.random();
                    c1[i] = self
                        .bounds
                        .reflect_gene(i, lo - ext + u * (hi - lo + 2.0 * ext));
                }
                // Child 2: heuristic crossover, a step beyond the better parent
                // away from the worse one.
                if let Some(c2) = c2.as_deref_mut() {
                    let (w, l) = if better(&self.values, a, b) {
                        (pa, pb)
                    } else {
                        (pb, pa)
                    };
                    let u: f64 = self.rng.random();
                    for i in 0..d {
                        c2[i] = self.bounds.reflect_gene(i, w[i] + u * (w[i] - l[i]));
                    }
                }
            }
            mutate(
                &mut self.rng,
                &self.bounds,
                c1,
                pa,
                pb,
                &self.sigma0,
                decay,
                params.mutation_rate,
            );
            if let Some(c2) = c2 {
                mutate(
                    &mut self.rng,
                    &self.bounds,
                    c2,
                    pa,
                    pb,
                    &self.sigma0,
                    decay,
                    params.mutation_rate,
                );
            }
            c += if two { 2 } else { 1 };
        }
    }

    /// Step 3 of [`Ga::step`]: uniform random immigrants after the survivors and offspring,
    /// filling the shortfall of a collapsed population.
    fn add_immigrants(&mut self, s: usize) {
        let params = self.config.params();
        let (p, d, r) = (params.population, self.dim, params.replaced);
        for slot in s + r..p {
            for i in 0..d {
                let u: f64 = self.rng.random();
                let (lo, hi) = (self.bounds.lower()[i], self.bounds.upper()[i]);
                self.next[slot * d + i] = (lo + u * (hi - lo)).min(hi);
            }
        }
    }

    /// Step 4 of [`Ga::step`]: evaluates the newcomers, makes the next population the current
    /// one and updates the best individual, the history and the stall count.
    fn evaluate_next(&mut self, s: usize) {
        let params = self.config.params();
        let (p, d) = (params.population, self.dim);
        evaluate(
            &self.objective,
            &self.next[s * d..],
            &mut self.next_values[s..],
            d,
            params.parallel,
        );
        self.evaluations += p - s;
        std::mem::swap(&mut self.pop, &mut self.next);
        std::mem::swap(&mut self.values, &mut self.next_values);
        self.n_survivors = s;
        self.best = argmin(&self.values);
        self.generation += 1;
        let best = self.best_value();
        self.history.push(best);
        if self.stall_ref - best > params.stall_tolerance {
            self.stall_ref = best;
            self.stall_count = 0;
        } else {
            self.stall_count += 1;
        }
    }

    /// The criterion that stops the run now, if any (checked in the order
    /// target, stall, generations).
    pub fn stop_reason(&self) -> Option<StopReason> {
        let params = self.config.params();
        if params.target.is_some_and(|t| self.best_value() <= t) {
            Some(StopReason::Target)
        } else if params
            .stall_generations
            .is_some_and(|s| self.stall_count >= s)
        {
            Some(StopReason::Stall)
        } else if self.generation >= params.max_generations {
            Some(StopReason::Generations)
        } else {
            None
        }
    }

    /// Steps until [`Ga::stop_reason`] says stop, then returns the result.
    pub fn run(mut self) -> GaResult {
        loop {
            if let Some(stop) = self.stop_reason() {
                return self.into_result(stop);
            }
            self.step();
        }
    }

    /// The result so far, with the given stop reason.
    pub fn into_result(self, stop: StopReason) -> GaResult {
        GaResult {
            best: self.best().to_vec(),
            best_value: self.best_value(),
            generations: self.generation,
            evaluations: self.evaluations,
            stop,
            history: self.history,
        }
    }
}

impl<F> Ga<F> {
    /// Best individual of the current population (the best ever seen: the GA is elitist).
    pub fn best(&self) -> &[f64] {
        &self.pop[self.best * self.dim..(self.best + 1) * self.dim]
    }

    /// Value of [`Ga::best`].
    pub fn best_value(&self) -> f64 {
        self.values[self.best]
    }

    /// The current population, one slice per individual.
    pub fn population(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.pop.chunks_exact(self.dim)
    }

    /// Objective values of [`Ga::population`] (NaN replaced by `+inf`).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of survivors kept by the last step (0 before the first step).
    pub fn survivor_count(&self) -> usize {
        self.n_survivors
    }

    /// The survivors of the last step: the first [`Ga::survivor_count`] individuals,
    /// pairwise distinct under `distinct_tolerance`.
    pub fn survivors(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.pop[..self.n_survivors * self.dim].chunks_exact(self.dim)
    }

    /// Whether two individuals count as the same under this run's `distinct_tolerance`.
    pub fn same_individual(&self, a: &[f64], b: &[f64]) -> bool {
        same(a, b, &self.same_tol)
    }

    /// Generations run so far.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Objective evaluations so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Best value after each generation so far.
    pub fn history(&self) -> &[f64] {
        &self.history
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GaParams;

    #[test]
    fn survivors_are_distinct_even_with_a_coarse_tolerance() {
        let b = Bounds::cube(2, 0.0, 1.0).unwrap();
        let cfg = GaParams {
            distinct_tolerance: 0.15,
            seed: 3,
            ..GaParams::default()
        }
        .validate(&b)
        .unwrap();
        // Plateau objective: many near-equal individuals.
        let f = |x: &[f64]| ((x[0] * 4.0).floor() + (x[1] * 4.0).floor()).abs();
        let mut ga = Ga::new(f, &b, &cfg, &vec![vec![0.5, 0.5]; 10]).unwrap();
        for _ in 0..30 {
            ga.step();
            let s: Vec<&[f64]> = ga.survivors().collect();
            assert_eq!(s.len(), ga.survivor_count());
            for i in 0..s.len() {
                for j in 0..i {
                    assert!(!ga.same_individual(s[i], s[j]), "{:?} {:?}", s[i], s[j]);
                }
            }
            assert_eq!(ga.population().len(), 40);
        }
    }

    #[test]
    fn elitism_history_never_increases() {
        let b = Bounds::cube(3, -5.0, 5.0).unwrap();
        let cfg = GaParams::default().validate(&b).unwrap();
        let r = minimize(|x: &[f64]| x.iter().map(|v| v * v).sum(), &b, &cfg, &[]).unwrap();
        assert_eq!(r.history.len(), r.generations);
        assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
        assert_eq!(r.history.last().copied(), Some(r.best_value));
    }
}
