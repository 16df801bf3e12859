//! The GPU context: a `wgpu` device and queue, created headlessly or wrapped around a caller's.

use std::time::Duration;

use crate::error::{Error, Result};

/// Which adapter [`Gpu::new`] picks when several exist.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A discrete GPU, else integrated, else virtual, else a CPU (software) adapter.
    #[default]
    HighPerformance,
    /// A CPU (software) adapter such as lavapipe: deterministic, what the tests use.
    Cpu,
}

/// Parses the adapter names programs accept (the CLI's `RELOCBENCH_ADAPTER`, the Python
/// package's `adapter=`): `cpu` → [`AdapterPreference::Cpu`], `gpu` or `high-performance` →
/// [`AdapterPreference::HighPerformance`], ASCII case and surrounding blanks ignored.
///
/// ```
/// use relocbench::gpu::AdapterPreference;
/// assert_eq!(" CPU ".parse(), Ok(AdapterPreference::Cpu));
/// assert!("tpu".parse::<AdapterPreference>().is_err());
/// ```
impl std::str::FromStr for AdapterPreference {
    type Err = String;

    fn from_str(value: &str) -> std::result::Result<Self, String> {
        match value.trim().to_ascii_lowercase().as_str() {
            "cpu" => Ok(AdapterPreference::Cpu),
            "gpu" | "high-performance" | "highperformance" => Ok(AdapterPreference::HighPerformance),
            _ => Err(format!("adapter {value:?}: expected 'cpu', 'gpu' or 'high-performance'")),
        }
    }
}

/// Options for creating a headless [`Gpu`].
#[derive(Clone, Debug)]
pub struct GpuOptions {
    /// Which adapter to prefer.
    pub preference: AdapterPreference,
    /// Backends to consider. Vulkan by default (the GL fallback cannot render to `R32Float`).
    pub backends: wgpu::Backends,
    /// How long one wait for the GPU may take before it is reported as an error.
    pub poll_timeout: Duration,
}

/// High-performance adapter, Vulkan, a 120 s poll timeout. Pure: the library never reads the
/// environment (the CLI maps `RELOCBENCH_ADAPTER` onto [`GpuOptions::preference`]).
impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            preference: AdapterPreference::HighPerformance,
            backends: wgpu::Backends::VULKAN,
            poll_timeout: Duration::from_secs(120),
        }
    }
}

impl GpuOptions {
    /// The options the tests use: the CPU adapter when present.
    pub fn cpu() -> Self {
        GpuOptions { preference: AdapterPreference::Cpu, ..Default::default() }
    }
}

/// A device and queue plus what relocbench needs to know about them.
///
/// Cheap to clone (wgpu handles are reference counted). Every relocbench pipeline takes a `&Gpu`.
#[derive(Clone, Debug)]
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description (name, backend, device type).
    pub info: wgpu::AdapterInfo,
    poll_timeout: Duration,
}

fn rank(info: &wgpu::AdapterInfo, pref: AdapterPreference) -> u32 {
    use wgpu::DeviceType::*;
    match (pref, info.device_type) {
        (AdapterPreference::Cpu, Cpu) => 0,
        (AdapterPreference::HighPerformance, DiscreteGpu) => 0,
        (_, DiscreteGpu) => 1,
        (_, IntegratedGpu) => 2,
        (_, VirtualGpu) => 3,
        (_, Cpu) => 4,
        (_, Other) => 5,
    }
}

impl Gpu {
    /// A headless device on the preferred adapter (see [`GpuOptions`]).
    ///
    /// When no adapter exists, the error lists what the instance found and how to get a driver.
    /// Nothing process-wide is changed (Mesa may warn on stderr when `XDG_RUNTIME_DIR` is unset; a
    /// program that minds sets it at start, before it has threads).
    pub fn new(options: &GpuOptions) -> Result<Gpu> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = options.backends;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(options.backends));
        let mut report = String::new();
        if adapters.is_empty() {
            report.push_str(&format!("No adapters on backends {:?}.", options.backends));
        }
        let mut candidates: Vec<(u32, wgpu::Adapter)> = Vec::new();
        for a in adapters {
            let info = a.get_info();
            let f = a.get_downlevel_capabilities();
            let ok = f.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS);
            report.push_str(&format!(
                "found: {} ({:?}, {:?}, driver {} {}){}\n",
                info.name,
                info.backend,
                info.device_type,
                info.driver,
                info.driver_info,
                if ok { "" } else { " — rejected: no compute shaders" }
            ));
            if ok {
                candidates.push((rank(&info, options.preference), a));
            }
        }
        candidates.sort_by_key(|(r, _)| *r);
        let Some((_, adapter)) = candidates.into_iter().next() else {
            return Err(Error::NoAdapter { report });
        };
        let info = adapter.get_info();
        let device_desc = wgpu::DeviceDescriptor {
            label: Some("relocbench"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&device_desc))
            .map_err(|e| Error::Gpu(format!("request_device on {}: {e}", info.name)))?;
        Ok(Gpu { device, queue, info, poll_timeout: options.poll_timeout })
    }

    /// Wraps a device the caller already owns (e.g. an application's renderer).
    pub fn from_existing(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo) -> Gpu {
        Gpu { device, queue, info, poll_timeout: GpuOptions::default().poll_timeout }
    }

    /// A one-line description: adapter name, backend, type.
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.backend, self.info.device_type)
    }

    /// True for a software (CPU) adapter such as lavapipe.
    pub fn is_cpu(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Uploads an RGBA8 image as a sampled `Rgba8Unorm` texture (values unchanged, no sRGB).
    pub(crate) fn upload_rgba8(&self, image: &crate::image::ColorImage, label: &str) -> wgpu::Texture {
        let size = wgpu::Extent3d { width: image.width, height: image.height, depth_or_array_layers: 1 };
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        self.queue.write_texture(
            texture.as_image_copy(),
            bytemuck::cast_slice(&image.data),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * image.width),
                rows_per_image: None,
            },
            size,
        );
        texture
    }

    /// How long one wait for the GPU may take.
    pub(crate) fn poll_timeout(&self) -> Duration {
        self.poll_timeout
    }

    /// Blocks until the GPU finished all submitted work (bounded by the poll timeout).
    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::Wait { submission_index: None, timeout: Some(self.poll_timeout) })
            .map(|_| ())
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pure_default() {
        assert_eq!(GpuOptions::default().preference, AdapterPreference::HighPerformance);
        assert_eq!(GpuOptions::cpu().preference, AdapterPreference::Cpu);
    }
}

#[cfg(test)]
mod adapter_name_tests {
    use super::AdapterPreference;

    fn parse(v: &str) -> Option<AdapterPreference> {
        v.parse().ok()
    }

    #[test]
    fn adapter_preference_of_env_values() {
        assert_eq!(parse("cpu"), Some(AdapterPreference::Cpu));
        assert_eq!(parse(" CPU "), Some(AdapterPreference::Cpu));
        assert_eq!(parse("gpu"), Some(AdapterPreference::HighPerformance));
        assert_eq!(parse("high-performance"), Some(AdapterPreference::HighPerformance));
        assert_eq!(parse("lavapipe"), None);
        assert_eq!(parse(""), None);
    }
}
