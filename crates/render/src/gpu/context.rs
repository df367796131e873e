use thiserror::Error;

#[derive(Debug, Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found: install a Vulkan driver (on Debian/Ubuntu: `apt-get install mesa-vulkan-drivers` for the lavapipe software renderer)"
    )]
    NoAdapter,
    #[error("could not open the GPU device '{adapter}': {source}")]
    Device {
        adapter: String,
        #[source]
        source: wgpu::RequestDeviceError,
    },
}

/// A headless device and queue. Compute work needs no surface, so the adapter is
/// chosen without a display: this is what runs on lavapipe in CI.
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

impl GpuContext {
    /// Opens the best available adapter (high performance preferred, software
    /// fallback allowed) with the adapter's own limits, so large storage buffers work.
    pub fn new() -> Result<Self, GpuError> {
        // Compute needs only the native APIs; probing GL/EGL as well just prints driver
        // noise on headless machines. WGPU_BACKEND still overrides.
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::PRIMARY;
        let instance = wgpu::Instance::new(desc.with_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|_| GpuError::NoAdapter)?;
        let (device, queue) = Self::open(&adapter)?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    fn open(adapter: &wgpu::Adapter) -> Result<(wgpu::Device, wgpu::Queue), GpuError> {
        let features = adapter.features() & wgpu::Features::FLOAT32_FILTERABLE;
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("bubble"),
            required_features: features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|source| GpuError::Device {
            adapter: adapter.get_info().name,
            source,
        })
    }

    /// Human-readable adapter name and backend, reported in `--stats`.
    pub fn adapter_name(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }

    /// For GPU tests: a context, or `None` when no adapter exists and we are not in CI.
    /// With `CI` set a missing adapter is a hard failure, never a silent skip.
    pub fn for_tests() -> Option<Self> {
        match Self::new() {
            Ok(ctx) => Some(ctx),
            Err(e) if std::env::var_os("CI").is_some() => panic!("CI is set but {e}"),
            Err(e) => {
                eprintln!("skipping GPU test: {e}");
                None
            }
        }
    }
}
