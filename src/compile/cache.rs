//! Compiled models shared across the runs of a sweep or a regression.
//!
//! A parameter point that changes only table data (a crack level changes one mesh's
//! stiffness table) assembles to the same expression graph as its neighbours, so the
//! Jacobian, the tapes and the native code of the first such point serve every other one:
//! only the tables are swapped. The key is everything [`CompiledModel::timed`] reads from
//! the [`EquationSystem`] except the tables' values, compared in full (not by hash alone),
//! so a hit compiles exactly what a fresh compile would: the same tapes, the same code,
//! bit-identical runs. A parameter that reaches a constant of the equations (a mass, a
//! torque) gives another graph, hence another entry.

use super::{Backend, CompiledModel};
use crate::assemble::EquationSystem;
use crate::symbolic::{Node, NodeId};
use std::sync::Mutex;

/// How many compiled models a cache keeps (the oldest goes first): a sweep over the cases
/// of a model needs one per case, a sweep over a constant one per point, which a cache
/// cannot help.
const CAPACITY: usize = 32;

/// What a compiled model is made of, apart from its tables' values.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct CompileKey {
    backend: Backend,
    nodes: Vec<Node>,
    forces: Vec<NodeId>,
    force_terms: Vec<Vec<NodeId>>,
    aux_rates: Vec<NodeId>,
    switches: Vec<(String, NodeId)>,
    outputs: Vec<(String, String, NodeId)>,
    /// Coordinate names and inertias (as bits).
    coords: Vec<(String, u64)>,
    /// How many tables the code indexes (their periods and knots are data: a cracked
    /// tooth makes a sun mesh's table one revolution long instead of one mesh cycle).
    tables: usize,
}

impl CompileKey {
    fn of(sys: &EquationSystem, backend: Backend) -> Self {
        Self {
            backend,
            nodes: sys.graph.nodes().to_vec(),
            forces: sys.forces.clone(),
            force_terms: sys.force_terms.clone(),
            aux_rates: sys.aux_rates.clone(),
            switches: sys
                .switches
                .iter()
                .map(|s| (s.bearing.clone(), s.guard))
                .collect(),
            outputs: sys
                .outputs
                .iter()
                .map(|o| (o.name.clone(), o.unit.clone(), o.node))
                .collect(),
            coords: sys
                .coords
                .iter()
                .map(|c| (c.name.clone(), c.inertia.to_bits()))
                .collect(),
            tables: sys.tables.len(),
        }
    }
}

/// Compiled models by what they were compiled from; shared by reference between worker
/// threads (a sweep's plan owns one).
#[derive(Debug, Default)]
pub struct CompileCache {
    entries: Mutex<Vec<(CompileKey, CompiledModel)>>,
}

/// How [`CompileCache::compile`] got its model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CacheUse {
    /// Compiled now (and kept).
    Compiled,
    /// An earlier compile of the same equations, with this system's tables.
    Reused,
}

impl CompileCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The compiled model of `sys`: an earlier one of the same equations with `sys`'s
    /// tables, or a fresh compile that is then kept.
    pub fn compile(&self, sys: EquationSystem, backend: Backend) -> (CompiledModel, CacheUse) {
        let key = CompileKey::of(&sys, backend);
        let hit = self
            .lock()
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, m)| m.clone());
        if let Some(model) = hit {
            return (model.with_tables(sys.tables), CacheUse::Reused);
        }
        // Compiled outside the lock, so other workers are not held up; two workers that
        // miss together both compile, and the first one's model is kept.
        let model = CompiledModel::with_backend(sys, backend);
        let mut entries = self.lock();
        if !entries.iter().any(|(k, _)| *k == key) {
            if entries.len() == CAPACITY {
                entries.remove(0);
            }
            entries.push((key, model.clone()));
        }
        (model, CacheUse::Compiled)
    }

    /// Number of compiled models kept.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether nothing is kept yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(CompileKey, CompiledModel)>> {
        // A worker that panicked while holding the lock left the list whole (it only
        // pushes or removes whole entries), so the cache stays usable.
        self.entries
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Table;

    /// A one-mesh spur pair with the mesh's stiffness scaled by `scale` (a table change)
    /// and the pinion's mass `mass` (a constant of the equations).
    fn system(scale: f64, mass: f64) -> EquationSystem {
        let src = format!(
            "param rb_p = 3 mm * 19 * cos(20 deg) / 2\n\
             param rb_w = 3 mm * 31 * cos(20 deg) / 2\n\
             body pinion(mass = {mass} kg, inertia = 0.7 kg * rb_p^2 / 2, speed = 1200 rpm, base_radius = rb_p)\n\
             body wheel(mass = 1.8 kg, inertia = 1.8 kg * rb_w^2 / 2, base_radius = rb_w,\n\
                        position = [3 mm * 25, 0 m])\n\
             bearing pinion_bearing(body = pinion, stiffness = 1e8 N/m, damping = 1.5e3 N*s/m, clearance = 0.01 mm)\n\
             bearing wheel_bearing(body = wheel, stiffness = 1e8 N/m, damping = 1.5e3 N*s/m)\n\
             mesh pair(a = pinion, b = wheel, teeth = [19, 31], module = 3 mm, pressure_angle = 20 deg,\n\
                       damping = 2000 N*s/m,\n\
                       stiffness = table(period = 1, x = [0, 0.6, 0.6, 1], y = [{a}, {a}, {b}, {b}] N/m))\n\
             load drive(body = pinion, torque = 100 N*m)\n\
             load brake(body = wheel, torque = 100 N*m * 31 / 19)\n",
            a = 2.0e9 * scale,
            b = 1.2e9 * scale,
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pair.gear");
        std::fs::write(&path, src).unwrap();
        let loaded = crate::lang::load(&path, &Default::default()).expect("the test model loads");
        crate::assemble::assemble(&loaded.model).expect("the test model assembles")
    }

    /// Forces and Jacobian of `m` at a fixed state, as bits.
    fn evaluate(m: &CompiledModel) -> Vec<u64> {
        let mut ev = m.evaluator();
        let y: Vec<f64> = (0..m.state_len())
            .map(|i| 1e-6 * (i as f64 + 1.0))
            .collect();
        let modes = vec![0u8; m.num_switches()];
        let mut out = vec![0.0; m.state_len()];
        m.forces(&mut ev, 0.3, &y, &modes, false, &mut out);
        let mut bits: Vec<u64> = out.iter().map(|v| v.to_bits()).collect();
        m.force_jacobian(&mut ev, 0.3, &y, &modes, false, |_, _, v| {
            bits.push(v.to_bits())
        });
        bits
    }

    #[test]
    fn a_table_change_reuses_the_compile_and_evaluates_as_a_fresh_one() {
        let cache = CompileCache::new();
        let (_, first) = cache.compile(system(1.0, 1.0), Backend::Native);
        assert_eq!(first, CacheUse::Compiled);
        let (reused, second) = cache.compile(system(0.5, 1.0), Backend::Native);
        assert_eq!(second, CacheUse::Reused);
        assert_eq!(cache.len(), 1);
        let fresh = CompiledModel::with_backend(system(0.5, 1.0), Backend::Native);
        assert_eq!(evaluate(&reused), evaluate(&fresh));
        let scaled: Vec<&Table> = reused.tables.iter().collect();
        assert_eq!(
            scaled[0].eval(0.1),
            1e9,
            "the new table is the one evaluated"
        );
    }

    #[test]
    fn a_changed_constant_or_backend_compiles_again() {
        let cache = CompileCache::new();
        cache.compile(system(1.0, 1.0), Backend::Native);
        let (_, mass) = cache.compile(system(1.0, 1.5), Backend::Native);
        assert_eq!(mass, CacheUse::Compiled);
        let (_, backend) = cache.compile(system(1.0, 1.0), Backend::Interpreter);
        assert_eq!(backend, CacheUse::Compiled);
        assert_eq!(cache.len(), 3);
    }
}
