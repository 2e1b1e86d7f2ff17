//! Thin PyO3 bindings of `vertex-core`: convert, validate, release the GIL, map errors.
//! The user-facing API, its docs and its checks live in the `activevertex` Python package.

use std::collections::HashMap;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use vertex_core::geometry::{PeriodicBox, Vec2};
use vertex_core::motility::{Field, Frame, Hotspot};
use vertex_core::sim::{Counters, Event, Integrator, PulsedShearForce, ShearMode, ShearProtocol, SimConfig};
use vertex_core::{Error, mesh, model, sim};

create_exception!(activevertex, ActiveVertexError, PyException, "Base class of activevertex errors.");
create_exception!(activevertex, SimulationDivergedError, ActiveVertexError, "The state became non-finite or a cell inverted.");
create_exception!(activevertex, InvalidMeshError, ActiveVertexError, "A mesh invariant is violated.");

fn to_py(e: Error) -> PyErr {
    match &e {
        Error::InvalidParameter { .. } => PyValueError::new_err(e.to_string()),
        // The divergence's step, time and cell id (or None) as attributes of the exception.
        &Error::Diverged { step, time, cell, .. } => Python::attach(|py| {
            let err = SimulationDivergedError::new_err(e.to_string());
            let value = err.value(py);
            let set = [value.setattr("step", step), value.setattr("time", time), value.setattr("cell", cell)];
            set.into_iter().find_map(Result::err).unwrap_or(err)
        }),
        _ => InvalidMeshError::new_err(e.to_string()),
    }
}

fn points(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Vec2>> {
    let v = a.as_array();
    if v.ncols() != 2 {
        return Err(PyValueError::new_err(format!("{name} must have shape (n, 2), got {:?}", v.shape())));
    }
    Ok(v.rows().into_iter().map(|r| Vec2::new(r[0], r[1])).collect())
}

fn to_array<'py>(py: Python<'py>, p: &[Vec2]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = p.iter().flat_map(|v| [v.x, v.y]).collect();
    Array2::from_shape_vec((p.len(), 2), flat).expect("n × 2").into_pyarray(py)
}

fn make_box(b: Option<(f64, f64, f64)>) -> PyResult<Option<PeriodicBox>> {
    b.map(|(lx, ly, t)| PeriodicBox::new(lx, ly, t)).transpose().map_err(to_py)
}

/// A validated polygon mesh (immutable from Python).
#[pyclass(module = "activevertex._core", name = "Mesh", frozen)]
#[derive(Clone)]
struct PyMesh(mesh::Mesh);

#[pymethods]
impl PyMesh {
    /// Build from positions, CSR cell rings (offsets, indices) and an optional box (Lx, Ly, tilt).
    #[staticmethod]
    #[pyo3(signature = (vertices, offsets, indices, r#box=None))]
    fn from_arrays(
        vertices: PyReadonlyArray2<'_, f64>,
        offsets: PyReadonlyArray1<'_, i64>,
        indices: PyReadonlyArray1<'_, i64>,
        r#box: Option<(f64, f64, f64)>,
    ) -> PyResult<Self> {
        let pos = points(&vertices, "vertices")?;
        let (off, idx) = (offsets.as_array().to_vec(), indices.as_array().to_vec());
        let mut cells = Vec::with_capacity(off.len().saturating_sub(1));
        for w in off.windows(2) {
            let (s, e) = (w[0], w[1]);
            if s < 0 || e < s || e as usize > idx.len() {
                return Err(PyValueError::new_err("cells: offsets must be non-decreasing and within the index array"));
            }
            let ring: PyResult<Vec<u32>> = idx[s as usize..e as usize]
                .iter()
                .map(|&v| u32::try_from(v).map_err(|_| PyValueError::new_err(format!("cells: vertex index {v} is negative or too large"))))
                .collect();
            cells.push(ring?);
        }
        Ok(Self(mesh::Mesh::from_parts(pos, cells, make_box(r#box)?).map_err(to_py)?))
    }

    /// Regular honeycomb of unit-area hexagons.
    #[staticmethod]
    fn hexagonal(nx: usize, ny: usize, periodic: bool) -> PyResult<Self> {
        Ok(Self(mesh::Mesh::hexagonal(nx, ny, periodic).map_err(to_py)?))
    }

    /// A copy with the given stable ids; `next_vertex_id` (if given) sets the counter of new
    /// vertex ids exactly (it must exceed every vertex id), else the counter is kept, raised
    /// above the largest id if needed.
    #[pyo3(signature = (vertex_ids, cell_ids, next_vertex_id=None))]
    fn with_ids(&self, vertex_ids: Vec<u64>, cell_ids: Vec<u64>, next_vertex_id: Option<u64>) -> PyResult<Self> {
        let mut m = self.0.clone();
        m.set_ids(vertex_ids, cell_ids).map_err(to_py)?;
        if let Some(next) = next_vertex_id {
            m.set_next_vertex_id(next).map_err(to_py)?;
        }
        Ok(Self(m))
    }

    /// The id the next new vertex (T2) will get (ids are never reused).
    #[getter]
    fn next_vertex_id(&self) -> u64 {
        self.0.next_vertex_id()
    }

    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array(py, self.0.positions())
    }
    /// Cell rings as CSR `(offsets, indices)`.
    fn cells_csr<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>) {
        let mut off = vec![0i64];
        let mut idx = Vec::new();
        for ring in self.0.cells() {
            idx.extend(ring.iter().map(|&v| i64::from(v)));
            off.push(idx.len() as i64);
        }
        (off.into_pyarray(py), idx.into_pyarray(py))
    }
    fn vertex_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        self.0.vertex_ids().to_vec().into_pyarray(py)
    }
    fn cell_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        self.0.cell_ids().to_vec().into_pyarray(py)
    }
    #[getter]
    fn r#box(&self) -> Option<(f64, f64, f64)> {
        self.0.periodic_box().map(|b| (b.lx, b.ly, b.tilt))
    }
    fn areas<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        (0..self.0.n_cells()).map(|c| self.0.signed_area(c)).collect::<Vec<_>>().into_pyarray(py)
    }
    fn perimeters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        (0..self.0.n_cells()).map(|c| self.0.perimeter(c)).collect::<Vec<_>>().into_pyarray(py)
    }
    fn centroids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array(py, &(0..self.0.n_cells()).map(|c| self.0.centroid(c)).collect::<Vec<_>>())
    }
    /// Whether each vertex lies on the free boundary.
    fn boundary_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        (0..self.0.n_vertices() as u32).map(|v| self.0.is_boundary_vertex(v)).collect::<Vec<_>>().into_pyarray(py)
    }
    /// Raise `InvalidMeshError` naming the first violated invariant.
    fn validate(&self) -> PyResult<()> {
        self.0.validate().map_err(to_py)
    }
    /// A copy with new positions (same topology), validated.
    fn with_positions(&self, vertices: PyReadonlyArray2<'_, f64>) -> PyResult<Self> {
        let mut m = self.0.clone();
        m.set_positions(&points(&vertices, "vertices")?).map_err(to_py)?;
        m.validate().map_err(|e| PyValueError::new_err(format!("vertices: {e}")))?;
        Ok(Self(m))
    }
    /// A copy in a new periodic box; positions follow affinely if `affine`.
    fn with_box(&self, r#box: (f64, f64, f64), affine: bool) -> PyResult<Self> {
        let mut m = self.0.clone();
        let b = PeriodicBox::new(r#box.0, r#box.1, r#box.2).map_err(to_py)?;
        m.set_box(b, affine).map_err(to_py)?;
        Ok(Self(m))
    }
    fn __getnewargs__(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let _ = py;
        Err(PyValueError::new_err("pickle a Tissue, not its native mesh"))
    }
}

/// Energy model `U = Σ λ(A−A0)² + βP² + γP`.
#[pyclass(module = "activevertex._core", name = "Model", frozen)]
#[derive(Clone)]
struct PyModel(model::Model);

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (*, lam, a0, beta, gamma, boundary_tension=0.0))]
    fn new(lam: f64, a0: f64, beta: f64, gamma: f64, boundary_tension: f64) -> PyResult<Self> {
        let m = model::Model::new(lam, a0, beta, gamma).and_then(|m| m.with_boundary_tension(boundary_tension));
        Ok(Self(m.map_err(to_py)?))
    }
    fn energy(&self, mesh: &PyMesh) -> f64 {
        self.0.energy(&mesh.0)
    }
    fn forces<'py>(&self, py: Python<'py>, mesh: &PyMesh) -> Bound<'py, PyArray2<f64>> {
        to_array(py, &self.0.forces(&mesh.0))
    }
    fn stress<'py>(&self, py: Python<'py>, mesh: &PyMesh) -> Bound<'py, PyArray2<f64>> {
        let s = self.0.stress(&mesh.0);
        Array2::from_shape_fn((2, 2), |(i, j)| s[(i, j)]).into_pyarray(py)
    }
    /// Per-cell stresses, shape (n_cells, 2, 2).
    fn cell_stresses<'py>(&self, py: Python<'py>, mesh: &PyMesh) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<f64> = (0..mesh.0.n_cells())
            .flat_map(|c| {
                let s = self.0.cell_stress(&mesh.0, c);
                [s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]]
            })
            .collect();
        Array2::from_shape_vec((mesh.0.n_cells(), 4), rows).expect("n × 4").into_pyarray(py)
    }
}

/// A motility field, built by one of the static constructors.
#[pyclass(module = "activevertex._core", name = "MotilityField", frozen)]
#[derive(Clone)]
struct PyField(Field);

#[pymethods]
impl PyField {
    #[staticmethod]
    fn uniform(m: f64) -> Self {
        Self(Field::Uniform(m))
    }
    #[staticmethod]
    fn exponential(m0: f64, origin: (f64, f64), direction: (f64, f64), length: f64) -> Self {
        Self(Field::Exponential { m0, origin: Vec2::new(origin.0, origin.1), direction: Vec2::new(direction.0, direction.1), length })
    }
    #[staticmethod]
    fn hotspots(background: f64, centers: PyReadonlyArray2<'_, f64>, amplitudes: Vec<f64>, sigmas: Vec<f64>) -> PyResult<Self> {
        let c = points(&centers, "centers")?;
        if c.len() != amplitudes.len() || c.len() != sigmas.len() {
            return Err(PyValueError::new_err("hotspots: centers, amplitudes and sigmas must have the same length"));
        }
        let spots =
            c.into_iter().zip(amplitudes).zip(sigmas).map(|((center, amplitude), sigma)| Hotspot { center, amplitude, sigma }).collect();
        Ok(Self(Field::Hotspots { background, spots }))
    }
    #[staticmethod]
    fn per_cell(cell_ids: Vec<u64>, values: Vec<f64>) -> PyResult<Self> {
        if cell_ids.len() != values.len() {
            return Err(PyValueError::new_err("motility: need one value per cell id"));
        }
        Ok(Self(Field::PerCell(cell_ids.into_iter().zip(values).collect::<HashMap<_, _>>())))
    }
    /// Field values at points (NaN for per-cell fields).
    fn at<'py>(&self, py: Python<'py>, points_: PyReadonlyArray2<'_, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(points(&points_, "points")?.into_iter().map(|p| self.0.at(p).unwrap_or(f64::NAN)).collect::<Vec<_>>().into_pyarray(py))
    }
}

fn counters_dict(c: Counters) -> HashMap<&'static str, u64> {
    HashMap::from([
        ("t1", c.t1),
        ("t1_flip_flops", c.t1_flip_flops),
        ("t1_net", c.t1_net()),
        ("t1_boundary", c.t1_boundary),
        ("t1_rejected", c.t1_rejected),
        ("merges", c.merges),
        ("folds_reverted", c.folds_reverted),
        ("substeps", c.substeps),
        ("detached", c.detached),
        ("moves_rejected", c.moves_rejected),
        ("t2", c.t2),
        ("t2_rejected", c.t2_rejected),
        ("newton_iterations", c.newton_iterations),
        ("linear_iterations", c.linear_iterations),
    ])
}

/// The simulation engine. One Python thread per Simulation.
#[pyclass(module = "activevertex._core", name = "Simulation")]
struct PySim(sim::Simulation);

#[pymethods]
impl PySim {
    #[new]
    #[pyo3(signature = (mesh, model, *, dt, eta, motility, frame, seed, t1_length, t1_reset_factor, t2_area, threads, integrator, validate, implicit_tol=1e-10, t1_crossing=false, t1_flip_flop_window=1.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        mesh: &PyMesh,
        model: &PyModel,
        dt: f64,
        eta: f64,
        motility: &PyField,
        frame: &str,
        seed: u64,
        t1_length: f64,
        t1_reset_factor: f64,
        t2_area: f64,
        threads: Option<usize>,
        integrator: &str,
        validate: bool,
        implicit_tol: f64,
        t1_crossing: bool,
        t1_flip_flop_window: f64,
    ) -> PyResult<Self> {
        let frame = match frame {
            "material" => Frame::Material,
            "lab" => Frame::Lab,
            other => return Err(PyValueError::new_err(format!("frame must be \"material\" or \"lab\", got {other:?}"))),
        };
        let cfg = SimConfig {
            dt,
            eta,
            motility: motility.0.clone(),
            frame,
            seed,
            t1_length,
            t1_crossing,
            t1_flip_flop_window,
            t1_reset_factor,
            t2_area,
            threads,
            integrator: Integrator::from_name(integrator).map_err(to_py)?,
            implicit_tol,
            validate_every_step: validate,
        };
        Ok(Self(sim::Simulation::new(mesh.0.clone(), model.0, cfg).map_err(to_py)?))
    }

    /// Advance `steps`, releasing the GIL in chunks and checking for Ctrl-C between them.
    #[pyo3(signature = (steps, *, chunk = 2000))]
    fn run_steps(&mut self, py: Python<'_>, steps: u64, chunk: u64) -> PyResult<()> {
        let mut left = steps;
        while left > 0 {
            let n = left.min(chunk.max(1));
            let s = &mut self.0;
            py.detach(|| s.run_steps(n)).map_err(to_py)?;
            py.check_signals()?;
            left -= n;
        }
        Ok(())
    }
    fn mesh(&self) -> PyMesh {
        PyMesh(self.0.mesh().clone())
    }
    /// Largest eigenvalue of the energy's Hessian over the free vertices (power iteration),
    /// and the vertex id where its mode is largest.
    fn stiffest_mode(&mut self, py: Python<'_>) -> (f64, u64) {
        let s = &mut self.0;
        py.detach(|| s.stiffest_mode())
    }
    #[getter]
    fn step(&self) -> u64 {
        self.0.step()
    }
    #[getter]
    fn time(&self) -> f64 {
        self.0.time()
    }
    #[getter]
    fn counters(&self) -> HashMap<&'static str, u64> {
        counters_dict(self.0.counters())
    }
    fn set_timers(&mut self, on: bool) {
        self.0.set_timers(on);
    }
    /// The step timers as (steps, step, parallel, settle, t1_apart, t1_serial), None if off.
    fn timers(&self) -> Option<(u64, f64, f64, f64, u64, u64)> {
        self.0.timers().map(|t| (t.steps, t.step, t.parallel, t.settle, t.t1_apart, t.t1_serial))
    }
    /// Events since the last call: (kind, step, id_a, id_b, boundary) with kind 1 = T1
    /// (ids: the edge's vertices), 2 = T2 (ids: removed cell, merged vertex), 3 = corner
    /// merge (ids: removed vertex, the vertex it merged into), 4 = detachment of a cell
    /// hanging on one edge at the free boundary (id_a: the cell).
    fn take_events<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<u64>> {
        let rows: Vec<u64> = self
            .0
            .take_events()
            .into_iter()
            .flat_map(|e| match e {
                Event::T1 { step, vertices, boundary, .. } => [1, step, vertices.0, vertices.1, u64::from(boundary)],
                Event::T2 { step, cell, new_vertex } => [2, step, cell, new_vertex, 0],
                Event::Merge { step, removed, into } => [3, step, removed, into, 1],
                Event::Detach { step, cell } => [4, step, cell, 0, 1],
            })
            .collect();
        Array2::from_shape_vec((rows.len() / 5, 5), rows).expect("n × 5").into_pyarray(py)
    }
    fn cell_motilities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.0.cell_motilities().into_pyarray(py)
    }
    fn set_clamped(&mut self, ids: Vec<u64>) -> PyResult<()> {
        self.0.set_clamped(&ids).map_err(to_py)
    }
    fn set_external_forces(&mut self, ids: Vec<u64>, forces: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let f = points(&forces, "forces")?;
        if f.len() != ids.len() {
            return Err(PyValueError::new_err("forces: need one force per vertex id"));
        }
        self.0.set_external_forces(&ids.into_iter().zip(f).collect::<Vec<_>>()).map_err(to_py)
    }
    #[pyo3(signature = (f0=None, k0=0.0, phase=0.0, tau_on=1.0, tau_off=0.0, t_start=0.0))]
    fn set_body_force(&mut self, f0: Option<f64>, k0: f64, phase: f64, tau_on: f64, tau_off: f64, t_start: f64) -> PyResult<()> {
        let body = f0.map(|f0| PulsedShearForce::new(f0, k0, phase, tau_on, tau_off, t_start)).transpose().map_err(to_py)?;
        self.0.set_body_force(body);
        Ok(())
    }
    /// Impose `ε(t) = base + amplitude sin(ω (t − t0))` through the box ("box") or the
    /// clamped vertices ("clamped", fixed line y0); `mode=None` removes it.
    #[pyo3(signature = (mode=None, base=0.0, amplitude=0.0, omega=0.0, t0=0.0, y0=0.0))]
    fn set_shear(&mut self, mode: Option<&str>, base: f64, amplitude: f64, omega: f64, t0: f64, y0: f64) -> PyResult<()> {
        let protocol = match mode {
            None => None,
            Some("box") => Some(ShearProtocol::new(base, amplitude, omega, t0, ShearMode::Box).map_err(to_py)?),
            Some("clamped") => Some(ShearProtocol::new(base, amplitude, omega, t0, ShearMode::Clamped { y0 }).map_err(to_py)?),
            Some(other) => return Err(PyValueError::new_err(format!("mode must be \"box\" or \"clamped\", got {other:?}"))),
        };
        self.0.set_shear(protocol).map_err(to_py)
    }
    #[getter]
    fn imposed_strain(&self) -> Option<f64> {
        self.0.imposed_strain()
    }
    fn set_positions(&mut self, vertices: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        self.0.set_positions(&points(&vertices, "vertices")?).map_err(to_py)
    }
    fn set_box(&mut self, r#box: (f64, f64, f64), affine: bool) -> PyResult<()> {
        let b = PeriodicBox::new(r#box.0, r#box.1, r#box.2).map_err(to_py)?;
        self.0.set_box(b, affine).map_err(to_py)
    }
    /// Restart from a mesh (with its stable ids), step and counters.
    fn restore(&mut self, mesh: &PyMesh, step: u64, counters: HashMap<String, u64>) -> PyResult<()> {
        let get = |k: &str| counters.get(k).copied().unwrap_or(0);
        let c = Counters {
            t1: get("t1"),
            t1_flip_flops: get("t1_flip_flops"),
            t1_boundary: get("t1_boundary"),
            t1_rejected: get("t1_rejected"),
            merges: get("merges"),
            folds_reverted: get("folds_reverted"),
            substeps: get("substeps"),
            detached: get("detached"),
            moves_rejected: get("moves_rejected"),
            t2: get("t2"),
            t2_rejected: get("t2_rejected"),
            newton_iterations: get("newton_iterations"),
            linear_iterations: get("linear_iterations"),
        };
        self.0.restore(mesh.0.clone(), step, c).map_err(to_py)
    }
    /// The T1s a reverse T1 would still pair as a flip-flop: rows (step, lost_a, lost_b,
    /// gained_a, gained_b) of cell ids (2**64 − 1: the void at a free boundary), sorted.
    fn recent_t1(&self) -> Vec<[u64; 5]> {
        self.0.recent_t1().into_iter().map(|(s, l, g)| [s, l[0], l[1], g[0], g[1]]).collect()
    }
    /// Replace the record of recent T1s (a restart; rows as `recent_t1` gives them).
    fn set_recent_t1(&mut self, rows: Vec<[u64; 5]>) {
        self.0.set_recent_t1(&rows.into_iter().map(|r| (r[0], [r[1], r[2]], [r[3], r[4]])).collect::<Vec<_>>());
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMesh>()?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyField>()?;
    m.add_class::<PySim>()?;
    m.add("ActiveVertexError", m.py().get_type::<ActiveVertexError>())?;
    m.add("SimulationDivergedError", m.py().get_type::<SimulationDivergedError>())?;
    m.add("InvalidMeshError", m.py().get_type::<InvalidMeshError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    let mut names: Vec<&str> = counters_dict(Counters::default()).into_keys().collect();
    names.sort_unstable();
    m.add("COUNTER_NAMES", names)?;
    Ok(())
}
