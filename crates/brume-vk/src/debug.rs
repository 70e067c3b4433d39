//! The debug-utils messenger: counts what the validation layer reports.
use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Mutex;

/// What the validation layer has said so far. Shared by the instance and its users; it
/// lives until the last `Arc` is dropped, so it also collects the leak report printed when
/// the device and instance are destroyed.
#[derive(Debug, Default)]
pub struct ValidationLog {
    errors: AtomicU32,
    warnings: AtomicU32,
    messages: Mutex<Vec<String>>,
}

impl ValidationLog {
    /// Errors reported so far.
    pub fn error_count(&self) -> u32 {
        self.errors.load(Ordering::SeqCst)
    }

    /// Validation warnings (performance warnings are not counted).
    pub fn warning_count(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst)
    }

    /// The text of every error and warning kept so far.
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    /// `Ok` when no error was reported, otherwise [`crate::Error::Validation`] with the text.
    pub fn check(&self) -> crate::Result<()> {
        let count = self.error_count();
        if count == 0 {
            return Ok(());
        }
        let messages =
            self.messages().into_iter().filter(|m| m.starts_with("ERROR")).collect::<Vec<_>>().join("\n");
        Err(crate::Error::Validation { count, messages })
    }

    /// Panics with the messages when any error was reported: the test helper.
    #[track_caller]
    pub fn assert_clean(&self) {
        if let Err(e) = self.check() {
            panic!("{e}");
        }
    }

    fn record(
        &self,
        severity: vk::DebugUtilsMessageSeverityFlagsEXT,
        types: vk::DebugUtilsMessageTypeFlagsEXT,
        text: String,
    ) {
        let is_error = severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR);
        let is_warning = severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING)
            && !types.contains(vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE);
        if is_error {
            self.errors.fetch_add(1, Ordering::SeqCst);
        } else if is_warning {
            self.warnings.fetch_add(1, Ordering::SeqCst);
        } else {
            return;
        }
        let line = format!("{} {}", if is_error { "ERROR" } else { "WARNING" }, text);
        if std::env::var_os("BRUME_VALIDATION_QUIET").is_none() {
            eprintln!("[validation] {line}");
        }
        if let Ok(mut m) = self.messages.lock() {
            if m.len() < 1000 {
                m.push(line);
            }
        }
    }
}

/// The messenger callback; `user` points at the instance's [`ValidationLog`].
pub(crate) unsafe extern "system" fn callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    if data.is_null() || user.is_null() {
        return vk::FALSE;
    }
    // SAFETY: the layer passes a valid callback-data struct; `user` is the pointer of an
    // `Arc<ValidationLog>` that the Instance keeps alive past the messenger's lifetime.
    let (data, log) = unsafe { (&*data, &*(user as *const ValidationLog)) };
    let text = if data.p_message.is_null() {
        String::from("(no message)")
    } else {
        // SAFETY: p_message is a NUL-terminated string owned by the layer for this call.
        unsafe { CStr::from_ptr(data.p_message) }.to_string_lossy().into_owned()
    };
    log.record(severity, types, text);
    vk::FALSE
}

/// A messenger create-info that reports warnings and errors into `log`.
pub(crate) fn messenger_info(log: &ValidationLog) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(callback))
        .user_data(log as *const ValidationLog as *mut c_void)
}

/// A messenger of Brume's own on an engine's instance (e.g. the one wgpu made for Bevy):
/// every messenger sees every message, so a test can count what validation reports
/// while the engine only logs it. Needs VK_EXT_debug_utils on that instance; destroyed on
/// drop, before the instance.
pub struct ForeignMessenger {
    loader: ash::ext::debug_utils::Instance,
    raw: vk::DebugUtilsMessengerEXT,
    log: std::sync::Arc<ValidationLog>,
}

impl ForeignMessenger {
    /// Attaches a messenger that reports warnings and errors into a fresh [`ValidationLog`].
    ///
    /// # Safety
    /// `instance` is live, was created from `entry` with VK_EXT_debug_utils enabled, and
    /// outlives the messenger.
    pub unsafe fn attach(entry: &ash::Entry, instance: &ash::Instance) -> crate::Result<ForeignMessenger> {
        let log = std::sync::Arc::new(ValidationLog::default());
        let loader = ash::ext::debug_utils::Instance::new(entry, instance);
        // SAFETY: the caller's guarantees; the log outlives the messenger (held here).
        let raw = unsafe { loader.create_debug_utils_messenger(&messenger_info(&log), None) }?;
        Ok(ForeignMessenger { loader, raw, log })
    }

    /// What validation reported since the messenger was attached.
    pub fn log(&self) -> std::sync::Arc<ValidationLog> {
        self.log.clone()
    }
}

impl Drop for ForeignMessenger {
    fn drop(&mut self) {
        // SAFETY: created in attach, on an instance that outlives it.
        unsafe { self.loader.destroy_debug_utils_messenger(self.raw, None) };
    }
}
