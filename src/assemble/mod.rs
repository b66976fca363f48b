//! Residual equations assembled from generic component semantics.
//!
//! Every body DOF becomes a generalised coordinate (rigid joints alias coordinates, as
//! ModelingToolkit's alias elimination does). The state is y = [q, v]: n coordinates,
//! then their velocities. Elements contribute generalised forces by virtual work: an
//! element with deflection delta(q, t), stiffness k and damping c adds
//! `-(k delta + c delta') d delta / d q_i` to coordinate i, so stiffness matrices are
//! symmetric by construction (physics notes, "Deriving forces: use virtual work").
//! Rotating frames add centrifugal, Coriolis and Euler terms to translations. No code
//! here knows what a planetary gearbox is; see docs/equations.md.

mod bearing;
mod builder;
mod coordinates;
mod error;
mod load;
mod mesh;
mod output;
mod rotating_frame;
mod stop_times;
mod user_element;

pub use error::{AssembleError, AssembleErrorKind};

use crate::model::kinematics::MeshKinematics;
use crate::model::{Coord, InstanceModel, Table};
use crate::symbolic::{Graph, NodeId};
use builder::Builder;

/// A generalised coordinate.
#[derive(Clone, Debug)]
pub struct Coordinate {
    /// Display name (`sun.x`, `planet[2].rot`).
    pub name: String,
    /// The bodies' DOFs merged into it (more than one when a joint ties them).
    pub members: Vec<(usize, Coord)>,
    /// Generalised inertia: the sum of the members' masses or moments of inertia.
    pub inertia: f64,
    /// `m` for translations, `rad` for rotations.
    pub unit: &'static str,
}

/// One clearance switch: contact while `guard` > 0.
#[derive(Clone, Debug)]
pub struct ContactSwitch {
    /// The bearing's name.
    pub bearing: String,
    /// The switching function rho - clearance.
    pub guard: NodeId,
}

/// What one element written in the language adds to the equations, for
/// `gearc equations`.
#[derive(Clone, Debug)]
pub struct ElementTerms {
    /// The instance's name.
    pub name: String,
    /// The element definition it instantiates.
    pub definition: String,
    /// Its generalised force on each coordinate it acts on: (coordinate, term).
    pub terms: Vec<(usize, NodeId)>,
}

/// A named output expression.
#[derive(Clone, Debug)]
pub struct OutputExpr {
    /// The output's name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// Its expression.
    pub node: NodeId,
}

/// The assembled equation system: `inertia_i q_i'' = force_i(t, q, v, modes)` with the
/// state y = [q, v, aux]. A coordinate of zero inertia (a massless body) makes its
/// equation algebraic in the accelerations: the system is then a DAE (solved by IDA).
pub struct EquationSystem {
    /// The expression graph holding every expression below.
    pub graph: Graph,
    /// The generalised coordinates.
    pub coords: Vec<Coordinate>,
    /// Generalised force on each coordinate (including rotating-frame terms), so that
    /// `inertia * q_i'' = force_i`.
    pub forces: Vec<NodeId>,
    /// The terms each force is the sum of, in the order they were added (`forces[i]` is
    /// `Graph::sum(&force_terms[i])`), so the Jacobian can be taken term by term.
    pub force_terms: Vec<Vec<NodeId>>,
    /// Auxiliary states after [q, v]: angles of frames with a time-varying speed, with
    /// their rates (the frames' speeds) and the frames' names.
    pub aux_rates: Vec<NodeId>,
    /// Names of the auxiliary states.
    pub aux_names: Vec<String>,
    /// Clearance switches (bearings', then elements' gaps); mode k of the simulation
    /// belongs to switch k.
    pub switches: Vec<ContactSwitch>,
    /// Each element instance's contributions, in the model's order.
    pub elements: Vec<ElementTerms>,
    /// Output signals.
    pub outputs: Vec<OutputExpr>,
    /// Tables referenced by `Table` nodes (one per mesh).
    pub tables: Vec<Table>,
    /// Names of the tables (the meshes' names).
    pub table_names: Vec<String>,
    /// Each mesh's kinematics (same order as the model's meshes).
    pub mesh_kinematics: Vec<MeshKinematics>,
}

impl EquationSystem {
    /// Number of generalised coordinates n (the state has 2n entries).
    pub fn n(&self) -> usize {
        self.coords.len()
    }
}

/// Assembles the equation system of a model: coordinates (joints merged), then each
/// element kind's contribution by virtual work, then the outputs.
pub fn assemble(m: &InstanceModel) -> Result<EquationSystem, AssembleError> {
    let layout = coordinates::layout(m)?;
    let mut b = Builder::new(m, layout);
    for (bi, body) in m.bodies.iter().enumerate() {
        rotating_frame::contribute(&mut b, bi, body)?;
    }
    let mut switches = Vec::new();
    for (ki, br) in m.bearings.iter().enumerate() {
        bearing::contribute(&mut b, ki, br, &mut switches)?;
    }
    let mut kins = Vec::with_capacity(m.meshes.len());
    for (table, mesh) in m.meshes.iter().enumerate() {
        kins.push(mesh::contribute(&mut b, mesh, table)?);
    }
    for load in &m.loads {
        load::contribute(&mut b, load)?;
    }
    b.switches = switches;
    let mut elements = Vec::with_capacity(m.elements.len());
    for el in &m.elements {
        elements.push(ElementTerms {
            name: el.name.clone(),
            definition: el.definition.clone(),
            terms: user_element::contribute(&mut b, el)?,
        });
    }
    let switches = std::mem::take(&mut b.switches);
    let force_terms: Vec<Vec<NodeId>> = std::mem::take(&mut b.forces);
    let forces: Vec<NodeId> = force_terms.iter().map(|terms| b.g.sum(terms)).collect();
    b.accelerations = forces
        .iter()
        .zip(&b.layout.coords)
        .map(|(&f, c)| {
            (c.inertia > 0.0).then(|| {
                let m = b.g.constant(c.inertia);
                b.g.div(f, m)
            })
        })
        .collect();
    let outputs = output::assemble_outputs(&mut b)?;
    let aux_rates = b.aux.iter().map(|a| a.2).collect();
    let aux_names = b
        .aux
        .iter()
        .map(|a| format!("angle({})", m.frames[a.0].name))
        .collect();
    Ok(EquationSystem {
        graph: b.g,
        coords: b.layout.coords,
        forces,
        force_terms,
        aux_rates,
        aux_names,
        switches,
        elements,
        outputs,
        tables: m.meshes.iter().map(|mesh| mesh.stiffness.clone()).collect(),
        table_names: m
            .meshes
            .iter()
            .map(|mesh| format!("k_{}", mesh.name))
            .collect(),
        mesh_kinematics: kins,
    })
}
