//! The gathered scene: a `FogScene` whose lights sit in stable slots, one per entity, with
//! a free list and the dirty slot ranges the renderer uploads.
use brume_data::{FogScene, InputError, LocalLight};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::ops::Range;

/// What a free slot holds: unflagged and dark, so every consumer skips it (the fog
/// plugin packs it as an empty GPU slot, the reference ignores it).
pub fn empty_slot() -> LocalLight {
    LocalLight { intensity: brume_data::glam::Vec3::ZERO, atmosphere: false, ..Default::default() }
}

/// A multiply-rotate hash for entity keys (a few integers): the map is looked up once per
/// gathered light, and SipHash made that most of the hecs gather's time.
#[derive(Default, Clone, Copy)]
pub struct EntityHasher(u64);

impl Hasher for EntityHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type EntityMap<K, V> = HashMap<K, V, BuildHasherDefault<EntityHasher>>;

/// A [`FogScene`] kept up to date from an ECS world, keyed by entity `K`.
///
/// `scene().lights` is indexed by slot: an entity keeps its slot while it is gathered,
/// freed slots go on a free list and are reused first. Every write that changes a slot
/// marks it dirty; [`GatheredScene::dirty_ranges`] lists them as ranges for
/// `brume_fog::LightChanges::Ranges`, and [`GatheredScene::mark_uploaded`] clears them once
/// the renderer recorded a frame with them. In steady state nothing here allocates.
#[derive(Debug)]
pub struct GatheredScene<K> {
    scene: FogScene,
    slot_of: EntityMap<K, u32>,
    owner: Vec<Option<K>>,
    free: Vec<u32>,
    /// One bit per slot.
    dirty: Vec<u64>,
    ranges: Vec<Range<u32>>,
    ranges_stale: bool,
    /// Entities skipped for invalid values: the error and the value (unchanged, it is not
    /// validated again).
    invalid: EntityMap<K, (InputError, LocalLight)>,
    has_camera: bool,
}

impl<K> Default for GatheredScene<K> {
    fn default() -> Self {
        GatheredScene {
            scene: FogScene::default(),
            slot_of: EntityMap::default(),
            owner: Vec::new(),
            free: Vec::new(),
            dirty: Vec::new(),
            ranges: Vec::new(),
            ranges_stale: false,
            invalid: EntityMap::default(),
            has_camera: false,
        }
    }
}

impl<K: Copy + Eq + Hash + std::fmt::Debug> GatheredScene<K> {
    /// The scene as gathered so far (lights by slot; free slots hold [`empty_slot`]).
    pub fn scene(&self) -> &FogScene {
        &self.scene
    }

    /// The scene, for the parts the bridge does not gather (camera, settings, medium and
    /// ambient are overwritten by a `FogCamera` when there is one; the lights belong to
    /// the bridge: change them through [`GatheredScene::set_light`]).
    pub fn scene_mut_except_lights(&mut self) -> SceneParts<'_> {
        let s = &mut self.scene;
        SceneParts {
            camera: &mut s.camera,
            medium: &mut s.medium,
            sun: &mut s.sun,
            ambient: &mut s.ambient,
            settings: &mut s.settings,
            time: &mut s.time,
        }
    }

    /// Replaces the scene's fog volumes with `volumes` when they differ (texture `Arc`s
    /// compared by address), skipping invalid ones with a warning naming `key`. Returns
    /// whether anything changed; allocates only then.
    pub fn set_volumes<'v>(
        &mut self,
        volumes: impl Iterator<Item = (K, &'v brume_data::FogVolume)> + Clone,
    ) -> bool {
        let valid = |(k, v): &(K, &brume_data::FogVolume)| match v.validate("volume") {
            Ok(()) => true,
            Err(e) => {
                log::warn!("brume-ecs: skipping the fog volume of {k:?}: {e}");
                false
            }
        };
        let same_volume = |a: &brume_data::FogVolume, b: &brume_data::FogVolume| {
            let tex = match (&a.density, &b.density) {
                (None, None) => true,
                (Some(x), Some(y)) => std::sync::Arc::ptr_eq(x, y),
                _ => false,
            };
            tex && brume_data::FogVolume { density: None, ..a.clone() }
                == brume_data::FogVolume { density: None, ..b.clone() }
        };
        let current = &self.scene.volumes;
        let mut n = 0;
        let mut same = true;
        for (_, v) in volumes.clone().filter(|x| x.1.validate("volume").is_ok()) {
            if current.get(n).map(|c| !same_volume(c, v)).unwrap_or(true) {
                same = false;
                break;
            }
            n += 1;
        }
        if same && n == current.len() {
            return false;
        }
        self.scene.volumes = volumes.filter(valid).map(|(_, v)| v.clone()).collect();
        true
    }

    /// Whether a valid `FogCamera` was gathered: render only then (the default camera
    /// does not validate).
    pub fn has_camera(&self) -> bool {
        self.has_camera && self.scene.validate_view().is_ok()
    }

    pub(crate) fn set_has_camera(&mut self, on: bool) {
        self.has_camera = on;
    }

    /// The slot of `key`'s light, if it has one.
    pub fn slot(&self, key: K) -> Option<u32> {
        self.slot_of.get(&key).copied()
    }

    /// The entity in `slot`, if any.
    pub fn owner(&self, slot: u32) -> Option<K> {
        self.owner.get(slot as usize).copied().flatten()
    }

    /// Lights gathered (occupied slots).
    pub fn light_count(&self) -> usize {
        self.slot_of.len()
    }

    /// Entities skipped for invalid values, with what was wrong (until they are fixed or
    /// removed).
    pub fn skipped(&self) -> impl Iterator<Item = (&K, &InputError)> {
        self.invalid.iter().map(|(k, (e, _))| (k, e))
    }

    /// Sets `key`'s light, giving it a slot if it has none, and returns the slot. A light
    /// that fails validation is not stored: its slot, if any, is freed, a warning names
    /// the entity once, and it is listed by [`GatheredScene::skipped`]. Marks the slot
    /// dirty only when the stored light changes.
    pub fn set_light(&mut self, key: K, light: &LocalLight) -> Option<u32> {
        let slot = self.slot_of.get(&key).copied();
        if let Some(s) = slot {
            if self.scene.lights[s as usize] == *light {
                return slot; // unchanged (and stored, so valid)
            }
        }
        if self.invalid.get(&key).is_some_and(|(_, last)| same_bits(last, light)) {
            return None; // still the same invalid value: skipped, already warned
        }
        if let Err(e) = light.validate(format_args!("entity {key:?}")) {
            self.free_slot(key);
            log::warn!("brume-ecs: skipping the light of entity {key:?}: {e}");
            self.invalid.insert(key, (e, light.clone()));
            return None;
        }
        if !self.invalid.is_empty() {
            self.invalid.remove(&key);
        }
        let slot = match slot {
            Some(s) => s as usize,
            None => {
                let s = match self.free.pop() {
                    Some(s) => s as usize,
                    None => {
                        self.scene.lights.push(empty_slot());
                        self.owner.push(None);
                        self.scene.lights.len() - 1
                    }
                };
                self.slot_of.insert(key, s as u32);
                self.owner[s] = Some(key);
                s
            }
        };
        self.scene.lights[slot].clone_from(light);
        self.mark(slot);
        Some(slot as u32)
    }

    /// Frees `key`'s slot (it becomes [`empty_slot`] and dirty) and forgets it was invalid.
    /// Returns the slot.
    pub fn remove_light(&mut self, key: K) -> Option<u32> {
        if !self.invalid.is_empty() {
            self.invalid.remove(&key);
        }
        self.free_slot(key)
    }

    /// Frees `key`'s slot, if it has one (the invalid list is left as it is).
    fn free_slot(&mut self, key: K) -> Option<u32> {
        let slot = self.slot_of.remove(&key)?;
        let s = slot as usize;
        self.owner[s] = None;
        self.scene.lights[s] = empty_slot();
        self.free.push(slot);
        self.mark(s);
        Some(slot)
    }

    /// Occupied slots and their entities.
    pub fn occupied(&self) -> impl Iterator<Item = (u32, K)> + '_ {
        self.owner.iter().enumerate().filter_map(|(s, o)| o.map(|k| (s as u32, k)))
    }

    fn mark(&mut self, slot: usize) {
        let word = slot / 64;
        if word >= self.dirty.len() {
            self.dirty.resize(word + 1, 0);
        }
        self.dirty[word] |= 1 << (slot % 64);
        self.ranges_stale = true;
    }

    /// The dirty slots since the last [`GatheredScene::mark_uploaded`], as sorted,
    /// disjoint, maximal ranges.
    pub fn dirty_ranges(&mut self) -> &[Range<u32>] {
        if self.ranges_stale {
            self.ranges.clear();
            let mut open: Option<u32> = None;
            for (w, &bits) in self.dirty.iter().enumerate() {
                if bits == 0 && open.is_none() {
                    continue;
                }
                if bits == u64::MAX && open.is_some() {
                    continue;
                }
                for b in 0..64 {
                    let slot = (w * 64 + b) as u32;
                    match (bits >> b & 1 == 1, open) {
                        (true, None) => open = Some(slot),
                        (false, Some(start)) => {
                            self.ranges.push(start..slot);
                            open = None;
                        }
                        _ => {}
                    }
                }
            }
            if let Some(start) = open {
                self.ranges.push(start..(self.dirty.len() * 64) as u32);
            }
            // Bits past the last slot are never set, so the last range ends in range.
            self.ranges_stale = false;
        }
        &self.ranges
    }

    /// What the renderer records a frame with: the scene and its dirty slot ranges (for
    /// `LightChanges::Ranges`). Call [`GatheredScene::mark_uploaded`] once it is recorded.
    pub fn frame(&mut self) -> (&FogScene, &[Range<u32>]) {
        self.dirty_ranges();
        (&self.scene, &self.ranges)
    }

    /// The renderer recorded a frame with every dirty slot: clear them.
    pub fn mark_uploaded(&mut self) {
        self.dirty.iter_mut().for_each(|w| *w = 0);
        self.ranges.clear();
        self.ranges_stale = false;
    }
}

/// Bit-for-bit equality (a NaN equals the same NaN): an invalid light is often invalid for
/// a NaN, which `==` never finds unchanged.
fn same_bits(a: &LocalLight, b: &LocalLight) -> bool {
    let v = |x: brume_data::glam::Vec3| x.to_array().map(f32::to_bits);
    let kind = |k: &brume_data::LightKind| match k {
        brume_data::LightKind::Point => None,
        brume_data::LightKind::Spot { direction, inner_angle_deg, outer_angle_deg } => {
            Some((v(*direction), inner_angle_deg.to_bits(), outer_angle_deg.to_bits()))
        }
    };
    v(a.position) == v(b.position)
        && v(a.intensity) == v(b.intensity)
        && a.range.map(f32::to_bits) == b.range.map(f32::to_bits)
        && a.volumetric_scale.to_bits() == b.volumetric_scale.to_bits()
        && (a.atmosphere, a.shadows, a.dimmed_by_medium) == (b.atmosphere, b.shadows, b.dimmed_by_medium)
        && kind(&a.kind) == kind(&b.kind)
}

/// Mutable access to the scene's non-light parts.
pub struct SceneParts<'a> {
    /// The camera.
    pub camera: &'a mut brume_data::Camera,
    /// The global medium.
    pub medium: &'a mut brume_data::Medium,
    /// The sun.
    pub sun: &'a mut Option<brume_data::Sun>,
    /// Uniform sky radiance.
    pub ambient: &'a mut brume_data::glam::Vec3,
    /// Volume settings.
    pub settings: &'a mut brume_data::FogSettings,
    /// Scene time, seconds (what the noise's wind moves with): the host sets it each frame.
    pub time: &'a mut f64,
}

#[cfg(test)]
#[allow(clippy::single_range_in_vec_init)]
mod tests {
    use super::*;
    use brume_data::glam::Vec3;

    fn light(x: f32) -> LocalLight {
        LocalLight { position: Vec3::new(x, 1.0, -5.0), range: Some(4.0), ..Default::default() }
    }

    #[test]
    fn slots_are_stable_reused_and_dirty_ranges_merge() {
        let mut t = GatheredScene::<u32>::default();
        for k in 0..130 {
            t.set_light(k, &light(k as f32));
        }
        assert_eq!(t.dirty_ranges(), &[0..130]);
        t.mark_uploaded();
        assert!(t.dirty_ranges().is_empty());
        // Unchanged writes are not dirty.
        t.set_light(5, &light(5.0));
        assert!(t.dirty_ranges().is_empty());
        t.set_light(5, &light(50.0));
        t.set_light(6, &light(60.0));
        t.set_light(64, &light(0.5));
        assert_eq!(t.dirty_ranges(), &[5..7, 64..65]);
        t.mark_uploaded();
        assert_eq!(t.remove_light(7), Some(7));
        assert_eq!(t.scene().lights[7], empty_slot());
        t.set_light(1000, &light(1.0));
        assert_eq!(t.slot(1000), Some(7), "a freed slot is reused");
        assert_eq!(t.dirty_ranges(), &[7..8]);
        assert_eq!(t.scene().lights.len(), 130);
    }

    #[test]
    fn invalid_lights_free_their_slot_and_are_listed() {
        let mut t = GatheredScene::<u32>::default();
        t.set_light(1, &light(0.0));
        t.mark_uploaded();
        let mut bad = light(0.0);
        bad.position.x = f32::NAN;
        t.set_light(1, &bad);
        assert_eq!(t.slot(1), None);
        assert_eq!(t.scene().lights[0], empty_slot());
        let (k, e) = t.skipped().next().expect("listed");
        assert_eq!(*k, 1);
        assert!(e.to_string().contains("entity 1.position"), "{e}");
        t.set_light(1, &light(2.0));
        assert_eq!(t.skipped().count(), 0);
        assert!(t.scene().validate().is_ok());
    }
}
