//! The Vulkan instance, with validation and synchronization validation switchable.
use crate::debug::{messenger_info, ValidationLog};
use crate::{Error, Result};
use ash::vk;
use std::ffi::{c_char, CStr};
use std::sync::Arc;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to create an [`Instance`].
#[derive(Clone, Debug)]
pub struct InstanceDesc {
    /// Application name shown to tools. Default `"brume"`.
    pub app_name: String,
    /// Enable VK_LAYER_KHRONOS_validation. Default: on when `BRUME_VALIDATION=1`.
    pub validation: bool,
    /// Also enable synchronization validation (needs `validation`). Default: same as `validation`.
    pub sync_validation: bool,
    /// More instance extensions to enable, by name (a window's surface extensions, from
    /// `ash_window::enumerate_required_extensions`). Default none.
    pub extensions: Vec<std::ffi::CString>,
}

impl Default for InstanceDesc {
    fn default() -> Self {
        let on = std::env::var("BRUME_VALIDATION").map(|v| v != "0" && !v.is_empty()).unwrap_or(false);
        InstanceDesc { app_name: "brume".into(), validation: on, sync_validation: on, extensions: Vec::new() }
    }
}

impl InstanceDesc {
    /// Validation and synchronization validation on: what every test uses.
    pub fn validated() -> Self {
        InstanceDesc { validation: true, sync_validation: true, ..Default::default() }
    }
}

/// The loader, the instance and (when enabled) the debug messenger.
pub struct Instance {
    pub(crate) entry: ash::Entry,
    pub(crate) raw: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub(crate) debug_utils: bool,
    log: Arc<ValidationLog>,
    validation: bool,
    /// False for an engine's instance wrapped by [`Instance::from_raw`]: not destroyed here.
    owned: bool,
}

impl Instance {
    /// Loads Vulkan and creates the instance.
    pub fn new(desc: &InstanceDesc) -> Result<Arc<Instance>> {
        // SAFETY: loading the system loader; failure is reported, not assumed away.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::Loader(e.to_string()))?;
        // SAFETY: plain queries on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }?;
        let has_layer =
            layers.iter().any(|l| l.layer_name_as_c_str().map(|n| n == VALIDATION_LAYER).unwrap_or(false));
        if desc.validation && !has_layer {
            return Err(Error::NoValidationLayer);
        }
        // SAFETY: as above.
        let exts = unsafe { entry.enumerate_instance_extension_properties(None) }?;
        let has_ext = |name: &CStr| {
            exts.iter().any(|e| e.extension_name_as_c_str().map(|n| n == name).unwrap_or(false))
        };
        let debug_utils = has_ext(ash::ext::debug_utils::NAME) || desc.validation;

        let app_name = std::ffi::CString::new(desc.app_name.clone()).unwrap_or_else(|_| c"brume".to_owned());
        let app = vk::ApplicationInfo::default()
            .application_name(&app_name)
            .engine_name(c"brume")
            .api_version(vk::API_VERSION_1_3);
        let mut layer_ptrs: Vec<*const c_char> = Vec::new();
        let mut ext_ptrs: Vec<*const c_char> = Vec::new();
        if desc.validation {
            layer_ptrs.push(VALIDATION_LAYER.as_ptr());
            ext_ptrs.push(ash::ext::validation_features::NAME.as_ptr());
        }
        if debug_utils {
            ext_ptrs.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        for e in &desc.extensions {
            if !has_ext(e) {
                return Err(Error::Invalid(format!("the Vulkan loader has no instance extension {e:?}")));
            }
            ext_ptrs.push(e.as_ptr());
        }
        let log = Arc::new(ValidationLog::default());
        let features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&features);
        // Chained for messages during vkCreateInstance / vkDestroyInstance (the leak
        // report); a second, separate messenger covers everything in between.
        let mut chained = messenger_info(&log);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_ptrs)
            .enabled_extension_names(&ext_ptrs);
        if desc.validation {
            info = info.push_next(&mut chained);
            if desc.sync_validation {
                info = info.push_next(&mut validation_features);
            }
        }
        // SAFETY: every pointer in `info` outlives this call.
        let raw = unsafe { entry.create_instance(&info, None) }?;
        let debug = if desc.validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &raw);
            let info = messenger_info(&log);
            // SAFETY: valid instance and create-info; destroyed in Drop.
            match unsafe { loader.create_debug_utils_messenger(&info, None) } {
                Ok(m) => Some((loader, m)),
                Err(e) => {
                    // SAFETY: nothing else was created from this instance yet.
                    unsafe { raw.destroy_instance(None) };
                    return Err(e.into());
                }
            }
        } else {
            None
        };
        Ok(Arc::new(Instance {
            entry,
            raw,
            debug,
            debug_utils,
            log,
            validation: desc.validation,
            owned: true,
        }))
    }

    /// Wraps an engine's own instance. Brume never destroys it; the engine must keep it
    /// alive until every Brume object is dropped. `debug_utils`: whether the engine
    /// enabled VK_EXT_debug_utils (then passes get debug labels and objects names). The
    /// engine's own validation messenger sees everything; [`Instance::validation_log`]
    /// stays empty.
    pub fn from_raw(entry: ash::Entry, raw: ash::Instance, debug_utils: bool) -> Arc<Instance> {
        Arc::new(Instance {
            entry,
            raw,
            debug: None,
            debug_utils,
            log: Arc::new(ValidationLog::default()),
            validation: false,
            owned: false,
        })
    }

    /// The log the messenger writes into (empty when validation is off).
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.log.clone()
    }

    /// Whether the validation layer is on.
    pub fn validation_enabled(&self) -> bool {
        self.validation
    }

    /// The raw ash instance, for hosts that create their own objects.
    pub fn raw(&self) -> &ash::Instance {
        &self.raw
    }

    /// The loader entry.
    pub fn entry(&self) -> &ash::Entry {
        &self.entry
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every child object holds an Arc<Instance> (through Device), so none is
        // alive now.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            if self.owned {
                self.raw.destroy_instance(None);
            }
        }
    }
}
