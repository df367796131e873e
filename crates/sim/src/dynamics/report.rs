//! What one step reports.

/// Figures for the statistics line of `bubble simulate`, measured on the state the
/// step committed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepReport {
    /// Steps completed so far (1 after the first step).
    pub step: u64,
    /// Simulated time after the step, in seconds.
    pub time: f64,
    /// The step actually taken (differs from the parameter with `Dt::Auto`).
    pub dt: f64,
    /// Sum of the component volumes.
    pub volume: f64,
    pub component_volumes: Vec<f64>,
    /// Per region id of a foam (entry 0 the outside's, minus the sum); empty for a
    /// plain mesh.
    pub region_volumes: Vec<f64>,
    pub area: f64,
    /// Largest `|V − V_target| / V_target` over the components (over the bubbles of a
    /// foam).
    pub volume_error: f64,
    /// Newton iterations of the normal volume correction, worst component (0 for
    /// `Scale`); for a foam, the region solves made.
    pub volume_iterations: u32,
    /// Conjugate-gradient iterations (0 for the semi-implicit integrator).
    pub cg_iterations: u32,
    /// Final `|r| / |b|` of the implicit solve (0 for semi-implicit).
    pub cg_residual: f64,
    /// Wall-clock milliseconds of the volume correction within `step`, the commit
    /// aside: a foam's region solve (its face passes, solves and moves, with the
    /// re-solves after a contact clamp but not the contact checks, which are
    /// `contact_ms`), a plain mesh's face pass and Newton on its cubic.
    pub volume_ms: f64,
    /// Wall-clock milliseconds spent in `step`.
    pub step_ms: f64,
    /// Contact clearances measured during this step (`SimParams::collision_safe`;
    /// 0 on most steps: see `crate::contact`).
    pub contact_refreshes: u32,
    /// Of `contact_refreshes`, those that measured the whole mesh.
    pub contact_measures: u32,
    /// Attempts rejected because some vertex would have left its contact
    /// allowance (each retried with a shorter step).
    pub contact_retries: u32,
    /// Vertices pulled back along their step to stay clear of contact.
    pub contact_clamped: u32,
    /// Wall-clock milliseconds of the contact checks within `step` (all attempts).
    pub contact_ms: f64,
}
