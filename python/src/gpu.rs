//! Gpu

use crate::common::*;

/// A GPU device (or lavapipe, the software Vulkan driver).
#[pyclass(name = "Gpu", module = "relocbench._relocbench", frozen)]
pub(crate) struct PyGpu {
    pub(crate) gpu: Gpu,
}

/// The GPU options of `adapter="auto"`: the defaults with the preference `RELOCBENCH_ADAPTER`
/// names, parsed as the CLI parses it (the library never reads the environment; this package,
/// a program like the CLI, does).
pub(crate) fn env_gpu_options() -> GpuOptions {
    let preference =
        std::env::var("RELOCBENCH_ADAPTER").ok().and_then(|v| v.parse().ok()).unwrap_or_default();
    GpuOptions { preference, ..Default::default() }
}

#[pymethods]
impl PyGpu {
    #[new]
    #[pyo3(signature = (adapter = "auto"))]
    fn new(py: Python<'_>, adapter: &str) -> PyResult<Self> {
        let options = match adapter {
            "auto" => env_gpu_options(),
            "gpu" => GpuOptions::default(),
            "cpu" => GpuOptions::cpu(),
            other => return Err(value_err(format!("adapter {other:?}: expected 'auto', 'gpu' or 'cpu'"))),
        };
        Ok(PyGpu { gpu: run(py, || Gpu::new(&options))? })
    }

    #[getter]
    fn name(&self) -> String {
        self.gpu.info.name.clone()
    }

    #[getter]
    fn kind(&self) -> &'static str {
        use relocbench::wgpu::DeviceType::*;
        match self.gpu.info.device_type {
            DiscreteGpu => "discrete-gpu",
            IntegratedGpu => "integrated-gpu",
            VirtualGpu => "virtual-gpu",
            Cpu => "cpu",
            Other => "other",
        }
    }

    #[getter]
    fn backend(&self) -> String {
        format!("{:?}", self.gpu.info.backend).to_lowercase()
    }

    #[getter]
    fn driver(&self) -> String {
        format!("{} {}", self.gpu.info.driver, self.gpu.info.driver_info).trim().to_string()
    }

    #[getter]
    fn is_cpu(&self) -> bool {
        self.gpu.is_cpu()
    }

    fn __repr__(&self) -> String {
        format!("Gpu({:?}, kind={:?}, backend={:?})", self.name(), self.kind(), self.backend())
    }
}
