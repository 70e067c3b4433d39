//! What the plugin allocates: the froxel volumes, the media buffers and the extinction
//! volume, the ESM atlas pair, the light clusters, the early-out tiles, the per-frame
//! slots (constants and scatter volume), the temporal history, and what `resize` retires.
//! All of it is made at creation (the history on the first temporal frame, the density
//! texels when a larger set of textures arrives); nothing is allocated per frame.
use super::pipelines::Pipelines;
use super::SunAtlasDesc;
use crate::media::GpuVolume;
use crate::serial::InFlight;
use crate::{FogConstants, FogMemory, FogSettings, GpuLight, Pass, Result, MAX_LIGHT_SHADOW_FACES};
use brume_vk::{
    vk, Buffer, BufferDesc, DescriptorSet, Device, Image, ImageDesc, MemoryLocation, Resource, Sampler,
    SamplerDesc, TexelView,
};
use std::sync::Arc;

/// Most slots in `FogScene::lights` (the light buffer, 64 bytes a slot, is 1 MiB).
pub const MAX_LIGHTS: usize = 16384;

/// Froxels per cluster along x, y, z and lights per cluster (fog_common.hlsli BIN_SIZE,
/// BIN_CAPACITY).
pub(crate) const BIN_SIZE: [u32; 3] = [8, 8, 4];
const BIN_CAPACITY: u64 = 128;

pub(crate) const F32X4: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
pub(crate) const GENERAL: vk::ImageLayout = vk::ImageLayout::GENERAL;

/// The froxel volumes only the compute phase touches.
pub(crate) struct Volumes {
    pub source: Image,
    pub extinction: Image,
}

/// The heterogeneous medium's GPU state (noise needs none: it is constants).
pub(crate) struct Media {
    /// This frame's fog volumes (`GpuVolume`), visible ones first: RGBA32F, eight a volume.
    pub volumes: Table,
    /// Every uploaded volume's density texels, one after another (R32F).
    pub texels: Table,
    /// f32s `texels` holds.
    pub texel_capacity: usize,
    /// The textures in `texels`, in upload order: held, so that an `Arc` the host drops
    /// cannot come back at the same address with other texels.
    pub textures: Vec<Arc<brume_data::DensityTexture>>,
    /// Whether a recorded frame holds `textures`' upload (false until a record succeeds).
    pub textures_current: bool,
    /// The extinction volume: (extra σt, its optical depth toward the sun).
    pub grid: (Image, Image),
    /// Scratch: this frame's packed volumes and texels to upload.
    pub volume_bytes: Vec<u8>,
    pub texel_bytes: Vec<u8>,
}

/// What one frame in flight owns: its constants, its scatter volume (q, tau: what apply
/// and the host's transparents read) and the fixed descriptor sets that bind them.
pub(crate) struct FrameSlot {
    pub constants: Buffer,
    pub q: Image,
    pub tau: Image,
    pub bins_set: DescriptorSet,
    /// The ESM blur's (x, y) sets.
    pub blur: Option<(DescriptorSet, DescriptorSet)>,
    /// q and tau are still in UNDEFINED (until the first frame that uses the slot).
    pub uninitialised: bool,
}

/// Temporal reprojection's state: two (J, σt) volume pairs read and written in turn. The
/// pair a frame writes holds its blended J and σt, which its scatter and apply read, and
/// which the next frame reprojects.
pub(crate) struct History {
    pub volumes: [(Image, Image); 2],
    /// The pair the next frame reads.
    pub read: usize,
    /// Frames accumulated in it (0: none yet, or reset).
    pub frames: u32,
    /// The camera rows of the frame that wrote it.
    pub camera: [[f32; 4]; 4],
    /// Still in UNDEFINED.
    pub uninitialised: bool,
}

impl History {
    /// Two pairs of froxel volumes of `resolution`, in UNDEFINED, for a view at `camera`.
    pub(crate) fn new(device: &Arc<Device>, resolution: [u32; 3], camera: [[f32; 4]; 4]) -> Result<History> {
        let pair = |i: usize| -> Result<(Image, Image)> {
            Ok((
                volume(device, &format!("fog history J {i}"), resolution)?,
                volume(device, &format!("fog history sigma_t {i}"), resolution)?,
            ))
        };
        Ok(History { volumes: [pair(0)?, pair(1)?], read: 0, frames: 0, camera, uninitialised: true })
    }

    /// The pair this frame writes: its blended (J, σt).
    pub(crate) fn written(&self) -> &(Image, Image) {
        &self.volumes[1 - self.read]
    }
}

/// The ESM atlas pair.
pub(crate) struct Esm {
    pub a: Image,
    pub b: Image,
    pub desc: SunAtlasDesc,
}

/// Something replaced by `resize` or a larger upload, kept until no frame in flight can
/// use it.
pub(crate) struct Retired {
    pub images: Vec<Image>,
    pub tables: Vec<Table>,
}

/// A buffer the fog uploads into (or a pass writes as a storage buffer) and its texel view,
/// which is how the shaders read it per cell, light and pixel: on lavapipe a storage buffer
/// read inside a loop goes lane by lane (docs/frame-plan.md, "Tables as texel buffers").
pub(crate) struct Table {
    /// Declared first: dropped before its buffer.
    pub texels: TexelView,
    pub buffer: Buffer,
}

impl Table {
    /// A device-local buffer of `bytes` bytes read as `format` texels.
    pub(crate) fn new(device: &Arc<Device>, name: &str, bytes: usize, format: vk::Format) -> Result<Table> {
        let buffer = storage_buffer(device, name, bytes)?;
        Ok(Table { texels: TexelView::new(device, &buffer, format, name)?, buffer })
    }

    /// The view, bound as a uniform texel buffer.
    pub(crate) fn read(&self) -> Resource<'_> {
        Resource::Texels(&self.texels)
    }

    /// The buffer, bound as a storage buffer (what writes it).
    pub(crate) fn write(&self) -> Resource<'_> {
        Resource::Buffer(&self.buffer)
    }
}

/// RGBA32F texels: four a light, five a light shadow face, eight a fog volume.
pub(crate) const TABLE_F32X4: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// Everything the passes read and write that the plugin owns.
pub(crate) struct Resources {
    /// Per frame in flight: the constants and the scatter volume, so a frame's compute
    /// phase (async compute) can run while the previous frame's apply reads its own.
    pub slots: Vec<FrameSlot>,
    /// Temporal reprojection's history, made on the first frame that asks for it.
    pub history: Option<History>,
    /// The light table, slot for slot as `FogScene::lights` (see [`crate::LightChanges`]).
    pub lights: Table,
    /// This frame's changed light slots as (old, new) pairs, for temporal reprojection.
    pub changed_lights: Table,
    pub light_faces: Table,
    pub sampler: Sampler,
    pub volumes: Volumes,
    pub media: Media,
    pub esm: Option<Esm>,
    /// Per-cluster light lists: (counts, indices), R32_UINT.
    pub bins: (Table, Table),
    /// Early out: each column's farthest opaque depth, then its 3x3 maximum.
    pub tile_depth: (Image, Image),
    /// The sun's visibility along each column ray (fog_sun_columns.cs, the sun edges),
    /// made on the first frame that plans them.
    pub sun_columns: Option<Table>,
    /// The lights' optical depth through the fog volumes (fog_light_paths.cs), made on
    /// the first frame that plans it and remade when the light slots outgrow it.
    pub light_paths: Option<(Table, usize)>,
    /// A 16-byte stand-in bound where an optional table is absent.
    pub stand_in_buffer: Table,
    /// (S, T) when asked for.
    pub debug: Option<(Image, Image)>,
    /// 1×1 stand-in bound where an optional image is absent.
    pub stand_in: Image,
    /// Replaced resources waiting for the frames in flight that may use them.
    pub retired: InFlight<Retired>,
}

pub(crate) fn storage_image(
    device: &Arc<Device>,
    name: &str,
    extent: [u32; 3],
    format: vk::Format,
) -> Result<Image> {
    let usage =
        vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
    Ok(Image::new(device, &ImageDesc { name, extent, is_3d: false, format, usage })?)
}

/// A froxel volume: always a 3D image, even with one slice.
pub(crate) fn volume(device: &Arc<Device>, name: &str, extent: [u32; 3]) -> Result<Image> {
    let usage =
        vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
    Ok(Image::new(device, &ImageDesc::d3(name, extent, F32X4, usage))?)
}

/// A device-local storage buffer the fog uploads into; it can also be read through a
/// [`TexelView`] (the hot tables: docs/frame-plan.md, "Tables as texel buffers").
pub(crate) fn storage_buffer(device: &Arc<Device>, name: &str, size: usize) -> Result<Buffer> {
    Ok(Buffer::new(
        device,
        &BufferDesc {
            name,
            size: size as u64,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuOnly,
        },
    )?)
}

/// Light clusters of a volume of `resolution` froxels.
pub(crate) fn cluster_count(resolution: [u32; 3]) -> u32 {
    resolution.iter().zip(BIN_SIZE).map(|(&n, b)| n.div_ceil(b)).product()
}

/// Columns of light clusters (across × down): the near-field lists.
pub(crate) fn cluster_columns(resolution: [u32; 3]) -> u32 {
    resolution[0].div_ceil(BIN_SIZE[0]) * resolution[1].div_ceil(BIN_SIZE[1])
}

/// Lights a near-field list holds (`NEAR_BIN_CAPACITY` in fog_common.hlsli).
pub(crate) const NEAR_BIN_CAPACITY: u64 = 16;

/// Entries a slice in the sun columns' table (`SUN_COLUMN_STEPS` in fog_common.hlsli).
pub(crate) const SUN_COLUMN_STEPS: u32 = 2;

/// The sun columns' table of a volume of `resolution` froxels: each column's visibility at
/// every slice boundary and between them, one f32 each; the apply reads it as R32F texels.
pub(crate) fn sun_columns(device: &Arc<Device>, [x, y, z]: [u32; 3]) -> Result<Table> {
    let entries = x as usize * y as usize * (z * SUN_COLUMN_STEPS + 1) as usize;
    Table::new(device, "fog sun columns", entries * 4, vk::Format::R32_SFLOAT)
}

/// Directions across the light paths' octahedral map (`LIGHT_PATH_DIRS` in
/// fog_light_paths.hlsli).
pub(crate) const LIGHT_PATH_DIRS: u32 = 48;
/// Distances from each light (`LIGHT_PATH_STEPS`).
pub(crate) const LIGHT_PATH_STEPS: u32 = 64;

/// The light paths' table for `slots` light slots (at least one): an RGBA32F texel per
/// direction and distance.
pub(crate) fn light_paths(device: &Arc<Device>, slots: usize) -> Result<Table> {
    let entries = slots.max(1) * (LIGHT_PATH_DIRS * LIGHT_PATH_DIRS * LIGHT_PATH_STEPS) as usize;
    Table::new(device, "fog light paths", entries * 16, TABLE_F32X4)
}

/// The debug S and T images of an output of `[w, h]` pixels.
pub(crate) fn debug_images(device: &Arc<Device>, [w, h]: [u32; 2]) -> Result<(Image, Image)> {
    Ok((
        storage_image(device, "fog inscatter S", [w, h, 1], F32X4)?,
        storage_image(device, "fog transmittance T", [w, h, 1], F32X4)?,
    ))
}

/// What [`Resources::new`] needs.
pub(crate) struct ResourcesDesc<'a> {
    pub settings: &'a FogSettings,
    pub output_size: [u32; 2],
    pub frames_in_flight: u32,
    pub sun_atlas: Option<SunAtlasDesc>,
    pub debug_outputs: bool,
}

impl Resources {
    /// Allocates everything (in UNDEFINED; the first recorded frame moves the images to
    /// GENERAL) and writes the per-slot sets that never change.
    pub(crate) fn new(
        device: &Arc<Device>,
        pipelines: &Pipelines,
        desc: &ResourcesDesc,
    ) -> Result<Resources> {
        let lights =
            Table::new(device, "fog lights", MAX_LIGHTS * std::mem::size_of::<GpuLight>(), TABLE_F32X4)?;
        let changed_lights = Table::new(
            device,
            "fog changed lights",
            2 * super::uploads::MAX_CHANGED_LIGHTS * std::mem::size_of::<GpuLight>(),
            TABLE_F32X4,
        )?;
        let light_faces =
            Table::new(device, "fog light shadow faces", MAX_LIGHT_SHADOW_FACES * 80, TABLE_F32X4)?;
        let sampler = Sampler::new(
            device,
            &SamplerDesc {
                name: "fog linear clamp",
                linear: true,
                address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            },
        )?;
        let r = desc.settings.resolution;
        let volumes = Volumes {
            source: volume(device, "fog source J", r)?,
            extinction: volume(device, "fog extinction", r)?,
        };
        let media = Media {
            volumes: Table::new(
                device,
                "fog volumes",
                brume_data::MAX_FOG_VOLUMES * std::mem::size_of::<GpuVolume>(),
                TABLE_F32X4,
            )?,
            texels: Table::new(device, "fog density texels", 16, vk::Format::R32_SFLOAT)?,
            texel_capacity: 4,
            textures: Vec::new(),
            textures_current: false,
            grid: (
                volume(device, "fog extinction volume sigma_t", desc.settings.extinction_volume)?,
                volume(device, "fog extinction volume sun depth", desc.settings.extinction_volume)?,
            ),
            volume_bytes: Vec::new(),
            texel_bytes: Vec::new(),
        };
        let esm = match desc.sun_atlas {
            Some(a) => {
                let extent = [a.size[0] / 2, a.size[1] / 2, 1];
                let ea = storage_image(device, "fog ESM atlas", extent, vk::Format::R32_SFLOAT)?;
                let eb = storage_image(device, "fog ESM blur temp", extent, vk::Format::R32_SFLOAT)?;
                Some(Esm { a: ea, b: eb, desc: a })
            }
            None => None,
        };
        // The clusters' lists, then one near-field list per column of clusters (apply's
        // near lights: fog_light_bins.cs).
        let (clusters, columns) = (cluster_count(r) as u64, cluster_columns(r) as u64);
        let bin_counts = Table::new(
            device,
            "fog light bin counts",
            ((clusters + columns) * 4) as usize,
            vk::Format::R32_UINT,
        )?;
        let bin_lights = Table::new(
            device,
            "fog light bins",
            ((clusters * BIN_CAPACITY + columns * NEAR_BIN_CAPACITY) * 4) as usize,
            vk::Format::R32_UINT,
        )?;
        let tile_depth = (
            storage_image(device, "fog column depth", [r[0], r[1], 1], vk::Format::R32_SFLOAT)?,
            storage_image(device, "fog tile depth", [r[0], r[1], 1], vk::Format::R32_SFLOAT)?,
        );
        let debug = if desc.debug_outputs { Some(debug_images(device, desc.output_size)?) } else { None };
        let stand_in = storage_image(device, "fog stand-in", [1, 1, 1], vk::Format::R32_SFLOAT)?;
        let mut res = Resources {
            slots: Vec::new(),
            history: None,
            lights,
            changed_lights,
            light_faces,
            sampler,
            volumes,
            media,
            esm,
            bins: (bin_counts, bin_lights),
            tile_depth,
            sun_columns: None,
            light_paths: None,
            stand_in_buffer: Table::new(device, "fog stand-in buffer", 16, vk::Format::R32_SFLOAT)?,
            debug,
            stand_in,
            retired: InFlight::default(),
        };
        for _ in 0..desc.frames_in_flight {
            res.add_slot(device, pipelines)?;
        }
        Ok(res)
    }

    /// One more frame slot: its constants, scatter volume (in UNDEFINED until the next
    /// recorded frame moves it to GENERAL) and the fixed sets that bind them.
    pub(crate) fn add_slot(&mut self, device: &Arc<Device>, pipelines: &Pipelines) -> Result<()> {
        let i = self.slots.len();
        let r = self.volumes.source.extent();
        let (bins, blur) = (pipelines.get(Pass::LightBins, 0)?, pipelines.get(Pass::ShadowBlurX, 0)?);
        let constants = FogConstants::create_buffer(device, &format!("fog constants {i}"))?;
        let q = volume(device, &format!("fog scatter q {i}"), r)?;
        let tau = volume(device, &format!("fog scatter tau {i}"), r)?;
        let bins_set = bins.set(&[
            ("fog_constants", Resource::Buffer(&constants)),
            ("lights", self.lights.write()),
            ("bin_counts", self.bins.0.write()),
            ("bin_lights", self.bins.1.write()),
        ])?;
        let blur = match &self.esm {
            Some(e) => Some((
                blur.set(&[
                    ("fog_constants", Resource::Buffer(&constants)),
                    ("src_esm", Resource::Image(&e.a, GENERAL)),
                    ("dst_esm", Resource::Image(&e.b, GENERAL)),
                ])?,
                blur.set(&[
                    ("fog_constants", Resource::Buffer(&constants)),
                    ("src_esm", Resource::Image(&e.b, GENERAL)),
                    ("dst_esm", Resource::Image(&e.a, GENERAL)),
                ])?,
            )),
            None => None,
        };
        self.slots.push(FrameSlot { constants, q, tau, bins_set, blur, uninitialised: true });
        Ok(())
    }

    /// The images a first frame moves out of UNDEFINED (the debug S/T, the frame slots and
    /// the history come and go on their own, see `FogPlugin::new_images`).
    pub(crate) fn fixed_images(&self) -> Vec<&Image> {
        let mut v = vec![
            &self.tile_depth.0,
            &self.tile_depth.1,
            &self.volumes.source,
            &self.volumes.extinction,
            &self.stand_in,
            &self.media.grid.0,
            &self.media.grid.1,
        ];
        v.extend(self.esm.iter().flat_map(|e| [&e.a, &e.b]));
        v
    }

    /// What the resources hold in device memory, by what they are for (docs/memory.md),
    /// with `sets` descriptor sets in the per-frame ring.
    pub(crate) fn memory(&self, sets: u64) -> FogMemory {
        let images = |list: &[&Image]| list.iter().map(|i| i.memory_bytes()).sum::<u64>();
        let buffers = |list: &[&Buffer]| list.iter().map(|b| b.memory_bytes()).sum::<u64>();
        let esm = self.esm.as_ref().map_or(0, |e| images(&[&e.a, &e.b]));
        FogMemory {
            volumes: images(&[
                &self.volumes.source,
                &self.volumes.extinction,
                &self.tile_depth.0,
                &self.tile_depth.1,
                &self.media.grid.0,
                &self.media.grid.1,
                &self.stand_in,
            ]) + esm,
            history: self
                .history
                .as_ref()
                .map_or(0, |h| h.volumes.iter().map(|(j, sigma)| images(&[j, sigma])).sum()),
            per_frame: self.slots.iter().map(|s| buffers(&[&s.constants]) + images(&[&s.q, &s.tau])).sum(),
            buffers: buffers(&[
                &self.lights.buffer,
                &self.light_faces.buffer,
                &self.bins.0.buffer,
                &self.bins.1.buffer,
                &self.media.volumes.buffer,
                &self.media.texels.buffer,
                &self.stand_in_buffer.buffer,
            ]) + self.sun_columns.as_ref().map_or(0, |t| t.buffer.memory_bytes())
                + self.light_paths.as_ref().map_or(0, |(t, _)| t.buffer.memory_bytes()),
            debug: self.debug.as_ref().map_or(0, |(s, t)| images(&[s, t])),
            retired: self
                .retired
                .iter()
                .map(|r| {
                    r.images.iter().map(Image::memory_bytes).sum::<u64>()
                        + r.tables.iter().map(|t| t.buffer.memory_bytes()).sum::<u64>()
                })
                .sum(),
            descriptor_sets: sets + self.slots.iter().map(|s| 2 + 2 * s.blur.is_some() as u64).sum::<u64>(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cluster_shape_matches_fog_common_hlsli() {
        let hlsl = include_str!("../../../../shaders_hlsl/include/fog_common.hlsli");
        let [x, y, z] = BIN_SIZE;
        assert!(hlsl.contains(&format!("#define BIN_SIZE uint3({x}u, {y}u, {z}u)")));
        assert!(hlsl.contains(&format!("#define BIN_CAPACITY {BIN_CAPACITY}u")));
        assert!(hlsl.contains(&format!("#define SUN_COLUMN_STEPS {SUN_COLUMN_STEPS}u")));
        let paths = include_str!("../../../../shaders_hlsl/include/fog_light_paths.hlsli");
        assert!(paths.contains(&format!("#define LIGHT_PATH_DIRS  {LIGHT_PATH_DIRS}u")));
        assert!(paths.contains(&format!("#define LIGHT_PATH_STEPS {LIGHT_PATH_STEPS}u")));
    }
}
