//! Live shader reload for `brume demo`: watches a shaders_hlsl/ folder (its `*.hlsl` and
//! `include/*.hlsli` modification times), and when anything changed compiles every entry
//! point (`*.cs.hlsl`, `*.vs.hlsl`, `*.ps.hlsl`) with brume-shaderc. All of them compiled:
//! they come back as a `ShaderSet` the caller makes its plugin (and host) with. Any
//! compile error: nothing changes (the last good modules and pipelines keep running) and
//! the error, naming the file and line, is returned for the overlay.
use brume_shaderc::{compile_hlsl, Stage};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// What a poll found.
#[derive(Clone, Debug, PartialEq)]
pub enum Reload {
    /// Every entry point compiled: the modules, for the plugin and host made next.
    Compiled(brume_shaders::ShaderSet),
    /// A compile failed; the error text (file, line, message).
    Failed(String),
}

/// The watcher.
pub struct ShaderWatcher {
    dir: PathBuf,
    stamps: HashMap<PathBuf, SystemTime>,
}

fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in [dir.to_path_buf(), dir.join("include")] {
        if let Ok(entries) = std::fs::read_dir(&d) {
            for e in entries.flatten() {
                let p = e.path();
                if matches!(p.extension().and_then(|x| x.to_str()), Some("hlsl") | Some("hlsli")) {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    out
}

impl ShaderWatcher {
    /// Watches `dir` (a shaders_hlsl/ folder); the files as they are now count as seen.
    pub fn new(dir: &Path) -> ShaderWatcher {
        let mut w = ShaderWatcher { dir: dir.to_path_buf(), stamps: HashMap::new() };
        w.changed();
        w
    }

    /// Whether any source's modification time changed (or a file came or went) since the
    /// last call.
    fn changed(&mut self) -> bool {
        let now: HashMap<PathBuf, SystemTime> = sources(&self.dir)
            .into_iter()
            .filter_map(|p| std::fs::metadata(&p).and_then(|m| m.modified()).ok().map(|t| (p, t)))
            .collect();
        let changed = now != self.stamps;
        self.stamps = now;
        changed
    }

    /// Checks for changes; `None` when nothing changed.
    pub fn poll(&mut self) -> Option<Reload> {
        if !self.changed() {
            return None;
        }
        Some(self.compile_all())
    }

    /// Compiles every entry point now; on success returns them as a set.
    pub fn compile_all(&self) -> Reload {
        let include = [self.dir.join("include")];
        let mut modules = BTreeMap::new();
        for path in sources(&self.dir) {
            let Some(file) = path.file_name().and_then(|f| f.to_str()) else { continue };
            let Some(stage) = Stage::from_file_name(file) else { continue };
            let name = file.trim_end_matches(".hlsl").to_string();
            match compile_hlsl(&path, stage, &include) {
                Ok(c) => {
                    modules.insert(name, c.words);
                }
                Err(e) => return Reload::Failed(e.to_string()),
            }
        }
        Reload::Compiled(brume_shaders::ShaderSet::new(modules))
    }
}
