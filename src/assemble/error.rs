//! Assembly errors: what the equation assembler refuses, each with its own code so a
//! user (and the broken-input corpus) can tell them apart.

use crate::model::Span;

/// Which rule of assembly a model broke. Each kind has a stable diagnostic code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssembleErrorKind {
    /// E0401: a joint ties a DOF that one of its bodies does not declare.
    JointMissingDof,
    /// E0402: a joint ties translations of bodies described in different frames.
    JointAcrossFrames,
    /// E0403: an off-centre body in a rotating frame is supported on the ground or on
    /// another frame (the support point would not be fixed).
    BearingOffCentreAnchor,
    /// E0404: a bearing joins off-axis bodies described in different frames.
    BearingAcrossFrames,
    /// E0405: a bearing with a radial clearance has different x and y stiffness or damping.
    AnisotropicClearance,
    /// E0406: a mesh's geometry cannot be built (same centre, off-centre gears in
    /// different frames, time-varying frame speed).
    MeshGeometry,
    /// E0407: a load acts on a DOF its body does not declare.
    LoadMissingDof,
    /// E0408: a built-in function called with the wrong number of arguments.
    FunctionArity,
    /// E0409: a frame's speed cannot be used where it is needed.
    FrameSpeed,
    /// E0410: an element states a force on a DOF its body does not declare.
    ElementMissingDof,
    /// E0411: an output reads the acceleration of a massless coordinate (its equation is
    /// algebraic, so its acceleration is not given by the forces).
    MasslessAcceleration,
}

impl AssembleErrorKind {
    /// The diagnostic code printed with the message.
    pub fn code(self) -> &'static str {
        match self {
            Self::JointMissingDof => "E0401",
            Self::JointAcrossFrames => "E0402",
            Self::BearingOffCentreAnchor => "E0403",
            Self::BearingAcrossFrames => "E0404",
            Self::AnisotropicClearance => "E0405",
            Self::MeshGeometry => "E0406",
            Self::LoadMissingDof => "E0407",
            Self::FunctionArity => "E0408",
            Self::FrameSpeed => "E0409",
            Self::ElementMissingDof => "E0410",
            Self::MasslessAcceleration => "E0411",
        }
    }
}

/// An assembly error, located at the declaration it concerns.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{message}")]
pub struct AssembleError {
    /// Which rule was broken (gives the code).
    pub kind: AssembleErrorKind,
    /// What went wrong, naming the elements involved.
    pub message: String,
    /// Where (the offending declaration).
    pub span: Span,
}

impl AssembleError {
    /// An error of `kind` at `span`.
    pub fn new(kind: AssembleErrorKind, message: String, span: &Span) -> Self {
        AssembleError {
            kind,
            message,
            span: span.clone(),
        }
    }

    /// The diagnostic code (`E0401` ...).
    pub fn code(&self) -> &'static str {
        self.kind.code()
    }
}
