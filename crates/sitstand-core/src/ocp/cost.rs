//! A cost as a sum of named terms, each `weight · Σᵢ wᵢ a(r)ᵢ²` (Crocoddyl's
//! `CostModelSum` of residual × activation), switched on and off and reweighted by
//! name; and the matching set of inequality constraints built from the same
//! residuals.

use super::activation::Activation;
use super::residual::{AtKnot, Needs, TermLibrary};
use super::terms::{Args, Term};
use crate::model::Model;
use crate::scalar::Scalar;
use std::ops::Range;

/// Where a term is evaluated in a shooting problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// At every knot `0..N`, times Δt (a quadrature of the integral).
    Running,
    /// At the final state only.
    Terminal,
}

/// One named term of a cost: `weight · Σᵢ wᵢ a(r)ᵢ²` with `r` the residual of a
/// term of library `R` (the planar [`Term`] by default), `a` its activation and
/// `wᵢ` the element weights.
#[derive(Clone, Debug)]
pub struct CostTerm<R = Term> {
    /// The term's name in its cost, unique there (`name = ...`, the term's kind by
    /// default): what reweighting, switching and the summary's shares refer to.
    pub name: String,
    /// The residual function of one knot.
    pub residual: R,
    /// How the residual becomes what is squared: identity, hinge or box.
    pub activation: Activation,
    /// Weight of the whole term.
    pub weight: f64,
    /// Per-element weights of the residual (before activation; a box's two
    /// hinges share them).
    pub element_weights: Vec<f64>,
    /// Knots before this one carry no weight (a jerk needs a previous knot).
    pub from_knot: usize,
    /// Whether the term counts: an inactive term keeps its place in the cost but
    /// adds no residual rows.
    pub active: bool,
}

impl<R: TermLibrary> CostTerm<R> {
    /// A quadratic term with unit element weights.
    pub fn new(name: impl Into<String>, residual: R, weight: f64) -> Self {
        let n = residual.dim();
        CostTerm {
            name: name.into(),
            residual,
            activation: Activation::Quadratic,
            weight,
            element_weights: vec![1.0; n],
            from_knot: 0,
            active: true,
        }
    }
    /// The same term with activation `a` (a hinge or a box instead of the square).
    pub fn with_activation(mut self, a: Activation) -> Self {
        self.activation = a;
        self
    }
    /// The same term with per-element weights `w` (one per residual element).
    pub fn with_element_weights(mut self, w: Vec<f64>) -> Self {
        self.element_weights = w;
        self
    }
    /// The same term weighted zero before knot `k` (a difference needs a previous
    /// knot).
    pub fn from_knot(mut self, k: usize) -> Self {
        self.from_knot = k;
        self
    }
    /// Weight of element `i` of the activated residual at knot `k`, times `scale`
    /// (a box's two hinges share the residual's element weights).
    fn element_weight(&self, i: usize, k: usize, scale: f64) -> f64 {
        if k < self.from_knot {
            0.0
        } else {
            self.weight * self.element_weights[i % self.residual.dim()] * scale
        }
    }

    /// Length of the activated residual.
    pub fn dim(&self) -> usize {
        self.activation.dim(self.residual.dim())
    }
    /// The term's consistency: activation and weights fit the residual, weights
    /// finite and not negative.
    pub fn check(&self) -> Result<(), String> {
        let n = self.residual.dim();
        self.activation.check(n)?;
        if self.element_weights.len() != n {
            return Err(format!(
                "weights: {} values, the residual has {n}",
                self.element_weights.len()
            ));
        }
        let bad = |w: f64| !(w >= 0.0 && w.is_finite());
        if bad(self.weight) {
            return Err(format!("weight: {} must be finite and ≥ 0", self.weight));
        }
        if let Some(i) = self.element_weights.iter().position(|&w| bad(w)) {
            return Err(format!("weights[{i}]: must be finite and ≥ 0"));
        }
        Ok(())
    }
}

/// An ordered sum of named terms. The residual vector stacks the active terms'
/// activated residuals in the order they were added.
#[derive(Clone, Debug)]
pub struct CostSum<R = Term> {
    terms: Vec<CostTerm<R>>,
}

impl<R> Default for CostSum<R> {
    fn default() -> Self {
        CostSum { terms: Vec::new() }
    }
}

impl<R: TermLibrary> CostSum<R> {
    /// An empty cost (zero, no residual rows).
    pub fn new() -> Self {
        CostSum::default()
    }

    /// Adds a term; its name must be new in this sum.
    pub fn add(&mut self, term: CostTerm<R>) -> Result<(), String> {
        term.check().map_err(|e| format!("{}: {e}", term.name))?;
        if self.terms.iter().any(|t| t.name == term.name) {
            return Err(format!(
                "a term named `{}` is already in the cost",
                term.name
            ));
        }
        self.terms.push(term);
        Ok(())
    }

    /// Every term, active or not, in the order added (the residual order).
    pub fn terms(&self) -> &[CostTerm<R>] {
        &self.terms
    }
    /// The term named `name`, if any.
    pub fn get(&self, name: &str) -> Option<&CostTerm<R>> {
        self.terms.iter().find(|t| t.name == name)
    }
    /// The term named `name`, to reweight or reshape in place.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut CostTerm<R>> {
        self.terms.iter_mut().find(|t| t.name == name)
    }
    /// Switches a term on or off; false if there is none by that name.
    pub fn set_active(&mut self, name: &str, active: bool) -> bool {
        self.get_mut(name).map(|t| t.active = active).is_some()
    }
    /// Sets a term's overall weight; false if there is none by that name.
    pub fn set_weight(&mut self, name: &str, weight: f64) -> bool {
        self.get_mut(name).map(|t| t.weight = weight).is_some()
    }
    /// Sets element `i` of a term's per-element weights (the weight of residual
    /// element `i`, before the term's overall weight and the stage's Δt); false if
    /// there is no term by that name or it has no element `i`.
    pub fn set_element_weight(&mut self, name: &str, i: usize, weight: f64) -> bool {
        self.get_mut(name)
            .and_then(|t| t.element_weights.get_mut(i))
            .map(|w| *w = weight)
            .is_some()
    }
    /// Removes every term.
    pub fn clear(&mut self) {
        self.terms.clear();
    }

    fn active(&self) -> impl Iterator<Item = &CostTerm<R>> {
        self.terms.iter().filter(|t| t.active)
    }

    /// Length of the stacked residual vector: the active terms' activated rows.
    pub fn dim(&self) -> usize {
        self.active().map(|t| t.dim()).sum()
    }

    /// The first active term needing what `available` lacks.
    pub fn check_needs(&self, available: Needs, stage: &str) -> Result<(), String> {
        for t in self.active() {
            if let Some(what) = t.residual.needs().missing(available) {
                return Err(format!(
                    "cost term `{}` ({}) needs {what}, which the {stage} stage does not have",
                    t.name,
                    t.residual.kind()
                ));
            }
        }
        Ok(())
    }

    /// The stacked activated residuals at `knot`.
    pub fn residuals<T: Scalar>(&self, knot: &mut R::Knot<'_, T>, r: &mut [T]) {
        let mut o = 0;
        for t in self.active() {
            let n = t.residual.dim();
            let m = t.activation.dim(n);
            t.residual.eval(knot, &mut r[o..o + m]);
            t.activation.apply(n, &mut r[o..o + m]);
            o += m;
        }
    }

    /// The residuals in least-squares form, `√wᵢ a(r)ᵢ` with the weights of
    /// [`CostSum::weights`], so that the sum of their squares is the cost (what a
    /// Gauss-Newton SQP takes).
    pub fn weighted_residuals<T: Scalar>(
        &self,
        knot: &mut R::Knot<'_, T>,
        scale: f64,
        r: &mut [T],
    ) {
        let k = knot.knot_index();
        self.residuals(knot, r);
        let mut o = 0;
        for t in self.active() {
            let m = t.dim();
            for i in 0..m {
                r[o + i] *= t.element_weight(i, k, scale).sqrt();
            }
            o += m;
        }
    }

    /// The weight of every residual at knot `k`, each times `scale` (Δt for a
    /// running cost, 1 for a terminal one).
    pub fn weights(&self, k: usize, scale: f64, w: &mut [f64]) {
        let mut o = 0;
        for t in self.active() {
            let m = t.dim();
            for i in 0..m {
                w[o + i] = t.element_weight(i, k, scale);
            }
            o += m;
        }
    }

    /// Each active term's index range in the residual vector.
    pub fn ranges(&self) -> Vec<(&str, Range<usize>)> {
        let mut o = 0;
        self.active()
            .map(|t| {
                let m = t.dim();
                o += m;
                (t.name.as_str(), o - m..o)
            })
            .collect()
    }
}

/// Inequality constraints `g(x) ≤ 0` from the same residuals: a bound above is
/// `r − upper ≤ 0`, below `lower − r ≤ 0`, a box both (Crocoddyl's
/// `ConstraintModelManager`). A shooting problem imposes them on the states.
/// Equalities `r = 0` (seed 001's closure of the chain) are kept apart, in the
/// order added.
#[derive(Clone, Debug)]
pub struct ConstraintManager<R = Term> {
    entries: Vec<(String, R, Activation)>,
    equalities: Vec<(String, R)>,
}

impl<R> Default for ConstraintManager<R> {
    fn default() -> Self {
        ConstraintManager {
            entries: Vec::new(),
            equalities: Vec::new(),
        }
    }
}

impl<R: TermLibrary> ConstraintManager<R> {
    /// No constraint.
    pub fn new() -> Self {
        ConstraintManager::default()
    }
    /// Adds a constraint; the activation must be a bound (not quadratic).
    pub fn add(
        &mut self,
        name: impl Into<String>,
        residual: R,
        bound: Activation,
    ) -> Result<(), String> {
        let name = name.into();
        if bound == Activation::Quadratic {
            return Err(format!(
                "constraint `{name}`: needs lower and/or upper bounds"
            ));
        }
        bound
            .check(residual.dim())
            .map_err(|e| format!("constraint `{name}`: {e}"))?;
        self.entries.push((name, residual, bound));
        Ok(())
    }
    /// Adds an equality `r = 0`; its name must be new among the equalities.
    pub fn add_equality(&mut self, name: impl Into<String>, residual: R) -> Result<(), String> {
        let name = name.into();
        if self.equalities.iter().any(|e| e.0 == name) {
            return Err(format!("an equality named `{name}` is already there"));
        }
        self.equalities.push((name, residual));
        Ok(())
    }
    /// Number of inequality rows `g ≤ 0` at one knot.
    pub fn dim(&self) -> usize {
        self.entries.iter().map(|e| e.2.dim(e.1.dim())).sum()
    }
    /// Number of equality rows `c = 0` at one knot.
    pub fn eq_dim(&self) -> usize {
        self.equalities.iter().map(|e| e.1.dim()).sum()
    }
    /// The equalities' residuals `c` at `knot`, stacked.
    pub fn equality_values<T: Scalar>(&self, knot: &mut R::Knot<'_, T>, c: &mut [T]) {
        let mut o = 0;
        for (_, residual) in &self.equalities {
            let n = residual.dim();
            residual.eval(knot, &mut c[o..o + n]);
            o += n;
        }
    }
    /// `g` at `knot`, stacked.
    pub fn values<T: Scalar>(&self, knot: &mut R::Knot<'_, T>, g: &mut [T]) {
        let mut o = 0;
        for (_, residual, bound) in &self.entries {
            let n = residual.dim();
            let m = bound.dim(n);
            residual.eval(knot, &mut g[o..o + m]);
            bound.apply_as_constraint(n, &mut g[o..o + m]);
            o += m;
        }
    }
}

/// A term as a scenario lists it: `[[cost]]` with `term`, optional `name`,
/// `weight`, `weights`, `lower`, `upper`, `stage` and `from_knot`, and the term's
/// own keys. Errors name the key.
pub fn parse_cost_term(table: &toml::Table, model: &Model) -> Result<(Stage, CostTerm), String> {
    let mut args = Args::new(table.clone());
    let kind = args
        .string("term")?
        .ok_or("term: missing (the term's name in the library)")?;
    let name = args.string("name")?.unwrap_or_else(|| kind.clone());
    let weight = args.f64("weight")?.unwrap_or(1.0);
    let weights = args.vec("weights")?;
    let lower = args.vec("lower")?;
    let upper = args.vec("upper")?;
    let stage = match args.string("stage")?.as_deref() {
        None | Some("running") => Stage::Running,
        Some("terminal") => Stage::Terminal,
        Some(other) => {
            return Err(format!(
                "stage: `{other}`, expected \"running\" or \"terminal\""
            ));
        }
    };
    let from_knot = match args.f64("from_knot")? {
        None => usize::from(kind == "jerk"),
        Some(k) if k >= 0.0 && k.fract() == 0.0 => k as usize,
        Some(k) => return Err(format!("from_knot: {k} is not a knot index")),
    };
    let residual = Term::from_args(&kind, &mut args, model)?;
    args.finish()?;
    let n = residual.dim();
    let activation = match (lower, upper) {
        (None, None) => Activation::Quadratic,
        (Some(l), None) => Activation::HingeBelow(l),
        (None, Some(u)) => Activation::HingeAbove(u),
        (Some(lower), Some(upper)) => Activation::Box { lower, upper },
    };
    let term = CostTerm {
        name,
        residual,
        activation,
        weight,
        element_weights: weights.unwrap_or(vec![1.0; n]),
        from_knot,
        active: true,
    };
    term.check()?;
    Ok((stage, term))
}
