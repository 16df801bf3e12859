//! Model

use crate::common::*;

/// A triangle mesh on the CPU.
#[pyclass(name = "Model", module = "relocbench._relocbench", frozen)]
pub(crate) struct PyModel {
    pub(crate) model: Arc<Model>,
}

#[pymethods]
impl PyModel {
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<(Self, Vec<String>)> {
        let (model, warnings) = run(py, || Model::load_with_report(&path))?;
        Ok((PyModel { model: Arc::new(model) }, warnings.iter().map(|w| w.to_string()).collect()))
    }

    #[staticmethod]
    #[pyo3(signature = (vertices, faces, uv=None, texture=None, colors=None, instance_ids=None, name="arrays".to_string()))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        vertices: PyReadonlyArray2<f32>,
        faces: PyReadonlyArray2<u32>,
        uv: Option<PyReadonlyArray2<f32>>,
        texture: Option<PyReadonlyArray3<u8>>,
        colors: Option<PyReadonlyArray2<u8>>,
        instance_ids: Option<PyReadonlyArray1<u32>>,
        name: String,
    ) -> PyResult<Self> {
        guard(|| {
            let contig = |what: &str| value_err(format!("{what}: array must be C-contiguous"));
            if vertices.shape()[1] != 3 || faces.shape()[1] != 3 {
                return Err(value_err("vertices and faces must have shape (N, 3) and (M, 3)"));
            }
            let v = vertices.as_slice().map_err(|_| contig("vertices"))?;
            let f = faces.as_slice().map_err(|_| contig("faces"))?;
            let mut m = Model { name, ..Default::default() };
            m.positions = v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
            m.triangles = f.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            if let Some(uv) = &uv {
                if uv.shape()[1] != 2 {
                    return Err(value_err("uv must have shape (N, 2)"));
                }
                m.uvs = Some(
                    uv.as_slice()
                        .map_err(|_| contig("uv"))?
                        .chunks_exact(2)
                        .map(|c| Vec2::new(c[0], c[1]))
                        .collect(),
                );
            }
            if let Some(t) = &texture {
                m.texture = Some(color_of(t)?);
            }
            if let Some(c) = &colors {
                if c.shape()[1] != 4 {
                    return Err(value_err("colors must have shape (N, 4) uint8"));
                }
                m.colors = Some(
                    c.as_slice()
                        .map_err(|_| contig("colors"))?
                        .chunks_exact(4)
                        .map(|c| [c[0], c[1], c[2], c[3]])
                        .collect(),
                );
            }
            if let Some(ids) = &instance_ids {
                m.instance_ids = Some(ids.as_slice().map_err(|_| contig("instance_ids"))?.to_vec());
            }
            if m.uvs.is_some() != m.texture.is_some() {
                return Err(value_err("uv and texture go together: give both or neither"));
            }
            m.validate().map_err(to_py)?;
            Ok(PyModel { model: Arc::new(m) })
        })
    }

    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    #[getter]
    fn vertex_count(&self) -> usize {
        self.model.positions.len()
    }

    #[getter]
    fn triangle_count(&self) -> usize {
        self.model.triangles.len()
    }

    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let n = self.model.positions.len();
        let flat: Vec<f32> = self.model.positions.iter().flat_map(|p| p.to_array()).collect();
        Array2::from_shape_vec((n, 3), flat).expect("n×3").into_pyarray(py)
    }

    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let n = self.model.triangles.len();
        let flat: Vec<u32> = self.model.triangles.iter().flatten().copied().collect();
        Array2::from_shape_vec((n, 3), flat).expect("n×3").into_pyarray(py)
    }

    #[getter]
    fn uv<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f32>>> {
        self.model.uvs.as_ref().map(|u| {
            let flat: Vec<f32> = u.iter().flat_map(|p| p.to_array()).collect();
            Array2::from_shape_vec((u.len(), 2), flat).expect("n×2").into_pyarray(py)
        })
    }

    #[getter]
    fn texture<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray3<u8>>> {
        self.model.texture.as_ref().map(|t| color_array(py, t))
    }

    #[getter]
    fn colors<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<u8>>> {
        self.model.colors.as_ref().map(|c| {
            let flat: Vec<u8> = c.iter().flatten().copied().collect();
            Array2::from_shape_vec((c.len(), 4), flat).expect("n×4").into_pyarray(py)
        })
    }

    #[getter]
    fn instance_ids<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<u32>>> {
        self.model.instance_ids.as_ref().map(|ids| PyArray1::from_slice(py, ids))
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, {} vertices, {} triangles, textured={}, instance_ids={})",
            self.model.name,
            self.model.positions.len(),
            self.model.triangles.len(),
            self.model.texture.is_some(),
            self.model.instance_ids.is_some()
        )
    }
}

pub(crate) fn color_array<'py>(py: Python<'py>, t: &ColorImage) -> Bound<'py, PyArray3<u8>> {
    let flat: Vec<u8> = t.data.iter().flatten().copied().collect();
    Array3::from_shape_vec((t.height as usize, t.width as usize, 4), flat).expect("h×w×4").into_pyarray(py)
}
