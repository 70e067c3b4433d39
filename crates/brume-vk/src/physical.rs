//! Physical-device choice: discrete, then integrated, then virtual, then CPU; a name
//! (`BRUME_DEVICE`, matched as a case-insensitive substring) overrides the order.
use crate::{Error, Result};
use ash::vk;

/// The kind of a physical device, in the order of preference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum DeviceKind {
    /// A discrete GPU.
    Discrete,
    /// An integrated GPU.
    Integrated,
    /// A virtual GPU.
    Virtual,
    /// A CPU implementation such as lavapipe.
    Cpu,
    /// Anything else.
    Other,
}

impl From<vk::PhysicalDeviceType> for DeviceKind {
    fn from(t: vk::PhysicalDeviceType) -> Self {
        match t {
            vk::PhysicalDeviceType::DISCRETE_GPU => DeviceKind::Discrete,
            vk::PhysicalDeviceType::INTEGRATED_GPU => DeviceKind::Integrated,
            vk::PhysicalDeviceType::VIRTUAL_GPU => DeviceKind::Virtual,
            vk::PhysicalDeviceType::CPU => DeviceKind::Cpu,
            _ => DeviceKind::Other,
        }
    }
}

/// What the choice looks at.
#[derive(Clone, Debug)]
pub struct PhysicalDeviceInfo {
    /// `deviceName`.
    pub name: String,
    /// Its kind.
    pub kind: DeviceKind,
    /// Supported API version (`VK_MAKE_API_VERSION`).
    pub api_version: u32,
}

/// Index of the device to use. Devices below Vulkan 1.3 are skipped. With `wanted`, the
/// first device whose name contains it (case-insensitive) wins, and no match is an error
/// that lists what exists.
pub fn choose_physical_device(devices: &[PhysicalDeviceInfo], wanted: Option<&str>) -> Result<usize> {
    let usable = |d: &PhysicalDeviceInfo| d.api_version >= vk::API_VERSION_1_3;
    let list = || devices.iter().map(|d| format!("{} ({:?})", d.name, d.kind)).collect::<Vec<_>>().join(", ");
    if devices.is_empty() {
        return Err(Error::NoDevice("the loader lists no physical device".into()));
    }
    if let Some(wanted) = wanted.filter(|w| !w.is_empty()) {
        let w = wanted.to_lowercase();
        return devices.iter().position(|d| usable(d) && d.name.to_lowercase().contains(&w)).ok_or_else(
            || {
                Error::NoDevice(format!(
                    "no Vulkan 1.3 device matches BRUME_DEVICE={wanted:?}; found: {}",
                    list()
                ))
            },
        );
    }
    devices
        .iter()
        .enumerate()
        .filter(|(_, d)| usable(d))
        .min_by_key(|(i, d)| (d.kind, *i))
        .map(|(i, _)| i)
        .ok_or_else(|| Error::NoDevice(format!("no device supports Vulkan 1.3; found: {}", list())))
}

#[cfg(test)]
mod tests {
    use super::*;
    fn dev(name: &str, kind: DeviceKind) -> PhysicalDeviceInfo {
        PhysicalDeviceInfo { name: name.into(), kind, api_version: vk::API_VERSION_1_3 }
    }

    #[test]
    fn prefers_discrete_then_integrated_then_cpu() {
        let d = [
            dev("llvmpipe", DeviceKind::Cpu),
            dev("Intel UHD", DeviceKind::Integrated),
            dev("RTX", DeviceKind::Discrete),
        ];
        assert_eq!(choose_physical_device(&d, None).unwrap(), 2);
        assert_eq!(choose_physical_device(&d[..2], None).unwrap(), 1);
        assert_eq!(choose_physical_device(&d[..1], None).unwrap(), 0);
    }

    #[test]
    fn name_overrides_and_unknown_name_is_an_error() {
        let d = [dev("llvmpipe (LLVM 15)", DeviceKind::Cpu), dev("RTX", DeviceKind::Discrete)];
        assert_eq!(choose_physical_device(&d, Some("LLVMPIPE")).unwrap(), 0);
        let e = choose_physical_device(&d, Some("radeon")).unwrap_err().to_string();
        assert!(e.contains("radeon") && e.contains("llvmpipe"), "{e}");
    }

    #[test]
    fn old_devices_are_skipped_and_none_is_an_error() {
        let mut old = dev("old", DeviceKind::Discrete);
        old.api_version = vk::API_VERSION_1_1;
        assert_eq!(choose_physical_device(&[old.clone(), dev("cpu", DeviceKind::Cpu)], None).unwrap(), 1);
        assert!(choose_physical_device(&[old], None).is_err());
        assert!(choose_physical_device(&[], None).unwrap_err().to_string().contains("mesa-vulkan-drivers"));
    }
}
