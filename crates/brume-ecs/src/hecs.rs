//! hecs: the same gather as a function over a `hecs::World`. hecs has no change ticks, so
//! each gathered light is compared with its slot (a changed value marks the slot dirty)
//! and slots whose entity was not seen this frame are freed.
use crate::{flagged_light, AtmosphereLight, DirectionalLight, FogCamera, FogLightSource, GatheredScene};
use crate::{LocalFogVolume, PointLight, SpotLight};

/// The bridge's state for one `hecs::World`.
#[derive(Debug, Default)]
pub struct HecsBridge {
    /// The scene and its light slots.
    pub gathered: GatheredScene<hecs::Entity>,
    /// Per slot, the frame its entity was last seen.
    seen: Vec<u32>,
    /// Per entity index (`Entity::id`), the slot it had: lets an unchanged light skip the
    /// map lookup (checked against the slot's owner, so a reused index cannot alias).
    hint: Vec<u32>,
    frame: u32,
    /// This frame's fog volumes, before they are compared with the scene's.
    volumes: Vec<(hecs::Entity, brume_data::FogVolume)>,
}

impl HecsBridge {
    /// Gathers the fog camera, the sun and every flagged [`PointLight`] and [`SpotLight`]
    /// of `world`; lights no longer flagged, no longer lights or despawned leave their
    /// slots. For an engine's own light types call [`HecsBridge::begin`],
    /// [`HecsBridge::gather_lights`] per type, then [`HecsBridge::finish`].
    pub fn gather(&mut self, world: &hecs::World) {
        self.begin(world);
        self.gather_lights::<PointLight>(world);
        self.gather_lights::<SpotLight>(world);
        self.finish();
    }

    /// Starts a frame: the camera and the sun.
    pub fn begin(&mut self, world: &hecs::World) {
        self.frame = self.frame.wrapping_add(1);
        if let Some((entity, camera)) = world.query::<(hecs::Entity, &FogCamera)>().iter().next() {
            crate::set_camera(&mut self.gathered, entity, camera);
        }
        let mut suns = world.query::<(&DirectionalLight, &AtmosphereLight)>();
        let sun = suns.iter().next().map(|(d, m)| d.sun(m));
        crate::set_sun(&mut self.gathered, sun);
        // Fog volumes (few): compared with the scene's, gathered again when they differ.
        // (A scratch list reused across frames: cloning a volume allocates nothing.)
        self.volumes.clear();
        for (e, v) in world.query::<(hecs::Entity, &LocalFogVolume)>().iter() {
            self.volumes.push((e, v.0.clone()));
        }
        self.gathered.set_volumes(self.volumes.iter().map(|(e, v)| (*e, v)));
    }

    /// Gathers the flagged lights of type `L`.
    pub fn gather_lights<L: FogLightSource + hecs::Component>(&mut self, world: &hecs::World) {
        for (entity, light, marker) in world.query::<(hecs::Entity, &L, &AtmosphereLight)>().iter() {
            let light = flagged_light(light, marker);
            let id = entity.id() as usize;
            let hinted = self.hint.get(id).copied().filter(|&s| self.gathered.owner(s) == Some(entity));
            let slot = match hinted {
                Some(s) if self.gathered.scene().lights[s as usize] == light => Some(s),
                _ => self.gathered.set_light(entity, &light),
            };
            if let Some(slot) = slot {
                let s = slot as usize;
                if s >= self.seen.len() {
                    self.seen.resize(s + 1, 0);
                }
                self.seen[s] = self.frame;
                if id >= self.hint.len() {
                    self.hint.resize(id + 1, u32::MAX);
                }
                self.hint[id] = slot;
            }
        }
    }

    /// Ends a frame: slots whose entity was not gathered this frame are freed.
    pub fn finish(&mut self) {
        for s in 0..self.seen.len() {
            if self.seen[s] != self.frame {
                if let Some(entity) = self.gathered.owner(s as u32) {
                    self.gathered.remove_light(entity);
                }
            }
        }
    }
}
